#!/usr/bin/env bash
# The `qhull` crate generates its bindings with bindgen, which loads libclang at build time.
# Installs Debian's libclang-dev when no libclang shared library is found. Idempotent.
set -euo pipefail
if [ -n "${LIBCLANG_PATH:-}" ] && ls "$LIBCLANG_PATH"/libclang*.so* >/dev/null 2>&1; then
  exit 0
fi
if ls /usr/lib/llvm-*/lib/libclang.so* /usr/lib/x86_64-linux-gnu/libclang.so* /usr/lib/x86_64-linux-gnu/libclang-[0-9]*.so* >/dev/null 2>&1; then
  exit 0
fi
command -v apt-get >/dev/null || { echo "setup: libclang is missing and apt-get is not available; install libclang-dev" >&2; exit 1; }
SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
echo "setup: installing libclang-dev (needed by the qhull crate's bindgen)"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends libclang-dev >/dev/null
