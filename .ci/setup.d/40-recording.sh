#!/usr/bin/env bash
# Tools for the recording tests (idempotent):
# - the `mcap` Python package (PyPI), an independent reader of the recordings;
set -euo pipefail

if ! python3 -c 'import mcap, sys; sys.exit(mcap.__version__ != "1.6.0")' >/dev/null 2>&1; then
    echo "installing mcap 1.6.0 (PyPI)"
    python3 -m pip install --quiet 'mcap==1.6.0'
fi
