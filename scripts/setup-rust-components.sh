#!/usr/bin/env bash
# `.ci/run` checks the formatting (`cargo fmt --check`) and the lints (`cargo clippy
# --all-targets -- -D warnings`). Adds the rustfmt and clippy components of the active
# toolchain with rustup when either is missing. Idempotent.
set -euo pipefail
missing=()
cargo fmt --version >/dev/null 2>&1 || missing+=(rustfmt)
cargo clippy --version >/dev/null 2>&1 || missing+=(clippy)
if [ ${#missing[@]} -eq 0 ]; then
  exit 0
fi
command -v rustup >/dev/null || { echo "setup: ${missing[*]} missing and rustup is not available; install the ${missing[*]} component(s) of your toolchain" >&2; exit 1; }
echo "setup: adding the rust component(s) ${missing[*]}"
rustup component add "${missing[@]}"
