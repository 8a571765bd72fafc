#!/usr/bin/env bash
# Tools for the recording, replay and live-view tests (idempotent):
# - the `mcap` Python package (PyPI), an independent reader of the recordings;
# - `chromium` (Debian), the headless browser that loads the live view.
set -euo pipefail

if ! python3 -c 'import mcap, sys; sys.exit(mcap.__version__ != "1.6.0")' >/dev/null 2>&1; then
    echo "installing mcap 1.6.0 (PyPI)"
    python3 -m pip install --quiet 'mcap==1.6.0'
fi

if ! command -v chromium >/dev/null 2>&1; then
    echo "installing chromium (Debian)"
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq
    apt-get install -y -qq chromium >/dev/null
fi
