#!/usr/bin/env bash
# One-time set-up, run by every make target through the .venv/.installed stamp:
# the system library Open3D needs, the virtual environment, the pinned packages, flexlib (editable).
set -euo pipefail
cd "$(dirname "$0")/.."

# Debian packages: libusb-1.0-0 for Open3D; chromium + chromium-driver for `make browser-test`.
MISSING=()
ldconfig -p 2>/dev/null | grep -q 'libusb-1.0.so.0' || MISSING+=(libusb-1.0-0)
command -v chromium >/dev/null || MISSING+=(chromium)
command -v chromedriver >/dev/null || MISSING+=(chromium-driver)
if [ ${#MISSING[@]} -gt 0 ]; then
  echo "[setup] installing Debian packages: ${MISSING[*]}"
  SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq "${MISSING[@]}" >/dev/null
fi

PYTHON="${PYTHON:-}"
if [ -z "$PYTHON" ]; then
  for cand in python3.11 python3; do
    if command -v "$cand" >/dev/null && "$cand" -c 'import sys; sys.exit(sys.version_info[:2] != (3, 11))'; then
      PYTHON="$cand"; break
    fi
  done
fi
[ -n "$PYTHON" ] || { echo "[setup] Python 3.11 is required (set PYTHON=/path/to/python3.11)" >&2; exit 1; }

[ -x .venv/bin/python ] || "$PYTHON" -m venv .venv
.venv/bin/python -m pip install -q --upgrade pip
# --no-compile: byte-compiling every installed module took half of the install (82 s -> 40 s on a fresh venv, 2
# cores); Python writes the .pyc of the modules actually imported on first import instead.
.venv/bin/python -m pip install -q --no-compile -r environment.txt
.venv/bin/python -m pip install -q --no-compile --no-deps -e .
touch .venv/.installed
echo "[setup] environment ready: $(.venv/bin/python --version), flexlib installed editable"
