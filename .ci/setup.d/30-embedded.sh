#!/usr/bin/env bash
# Tools for the embedded, C ABI and FMU tests (issue 5). Idempotent: each
# tool is installed only when it is missing.
set -euo pipefail

if ! command -v qemu-system-arm >/dev/null 2>&1; then
    echo "installing qemu-system-arm (Debian)"
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq qemu-system-arm >/dev/null
fi

if ! command -v cc >/dev/null 2>&1; then
    echo "installing a C compiler (Debian gcc)"
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq gcc libc6-dev >/dev/null
fi

if ! rustup target list --installed | grep -qx thumbv7em-none-eabihf; then
    rustup target add thumbv7em-none-eabihf
fi

if ! python3 -c 'import fmpy, sys; sys.exit(fmpy.__version__ != "0.3.32")' >/dev/null 2>&1; then
    echo "installing fmpy 0.3.32 (PyPI)"
    python3 -m pip install --quiet "fmpy==0.3.32"
fi
