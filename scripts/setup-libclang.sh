#!/usr/bin/env bash
# The `qhull` crate generates its bindings with bindgen, which loads libclang at build time.
# Installs Debian's libclang-dev when no libclang shared library is found. Idempotent.
set -euo pipefail
# One match among the usual places is enough (`ls a b` fails when any pattern is unmatched).
for f in ${LIBCLANG_PATH:+"$LIBCLANG_PATH"/libclang*.so*} /usr/lib/llvm-*/lib/libclang.so* \
  /usr/lib/x86_64-linux-gnu/libclang.so* /usr/lib/x86_64-linux-gnu/libclang-[0-9]*.so*; do
  if [ -e "$f" ]; then
    exit 0
  fi
done
command -v apt-get >/dev/null || { echo "setup: libclang is missing and apt-get is not available; install libclang-dev" >&2; exit 1; }
SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
echo "setup: installing libclang-dev (needed by the qhull crate's bindgen)"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends libclang-dev >/dev/null
