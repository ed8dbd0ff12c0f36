#!/usr/bin/env bash
# One-command set-up on a fresh Debian/Ubuntu machine (run as root or with sudo):
# the system library open3d needs, a CPU build of torch, then staticmap with its test and Ray extras in .venv.
set -euo pipefail
cd "$(dirname "$0")/.."

step() { echo "setup [$1/4] $2"; }

step 1 "libusb for open3d (apt-get, if missing)"
if ! ldconfig -p 2>/dev/null | grep -q 'libusb-1.0.so.0'; then
    if command -v apt-get >/dev/null 2>&1; then
        SUDO=""
        [ "$(id -u)" -ne 0 ] && SUDO="sudo"
        $SUDO apt-get update -qq
        $SUDO apt-get install -y -qq libusb-1.0-0
    else
        echo "setup: install libusb-1.0 with your package manager (open3d needs it)" >&2
    fi
fi

PYTHON="${PYTHON:-python3}"
[ -x .venv/bin/python ] || "$PYTHON" -m venv .venv
step 2 "torch into .venv (${STATICMAP_TORCH:-torch==2.13.0}; about a minute, quiet)"
# STATICMAP_TORCH picks the torch build; the default is the pinned CPU build.
# Unquoted on purpose: the variable may carry pip options (--index-url ...).
# shellcheck disable=SC2086
.venv/bin/python -m pip install -q ${STATICMAP_TORCH:-torch==2.13.0}
step 3 "staticmap with its test and ray extras into .venv (about a minute, quiet)"
.venv/bin/python -m pip install -q -e ".[test,ray]"
.venv/bin/staticmap --version
# The numba kernels ahead of time for this CPU (a build then skips numba's import and set-up);
# without a C compiler this fails and numba's JIT is used instead, with the same results.
# The C compiler's lines go to a log, not the screen.
step 4 "compiling the numba kernels for this CPU (about a minute; log: .venv/compile-kernels.log)"
.venv/bin/staticmap compile-kernels > .venv/compile-kernels.log 2>&1 \
    || echo "setup: compile-kernels failed (see .venv/compile-kernels.log): numba's JIT will be used" >&2
echo "setup: done. Activate the environment (source .venv/bin/activate), then: staticmap demo"
