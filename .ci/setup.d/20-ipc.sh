#!/usr/bin/env bash
# Tools for the real-time host and its iceoryx2 exchange (idempotent):
# - the `iceoryx2` Python package, for the Python client example and its test;
# - `cyclictest` (Debian rt-tests), the OS floor in the timing benchmarks.
set -euo pipefail

if ! python3 -c 'import iceoryx2' 2>/dev/null; then
    python3 -m pip install --quiet 'iceoryx2==0.10.0'
fi

if ! command -v cyclictest >/dev/null 2>&1; then
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq
    apt-get install -y -qq rt-tests >/dev/null
fi
