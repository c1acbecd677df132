#!/usr/bin/env bash
# Fetches MuJoCo 3.17.0's runtime library from the `mujoco` wheel on the Python package
# index, checks its sha256 and unpacks it into .mujoco/lib (git-ignored); installs
# libclang (Debian `libclang-dev`) when missing, which the `qhull` crate's bindgen needs at
# build time, and the rustfmt and clippy components that `.ci/run` uses. Idempotent.
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/setup-libclang.sh
./scripts/setup-rust-components.sh
LIB_DIR=.mujoco/lib
WHEEL=mujoco-3.17.0-cp311-cp311-manylinux_2_27_x86_64.manylinux_2_28_x86_64.whl
SHA256=d66928d86a2d1b601bbaa4dc11db50214d17d5301bb8afd84721313b67ff0874
if [ -f "$LIB_DIR/libmujoco.so.3.17.0" ] && [ -L "$LIB_DIR/libmujoco.so" ]; then
  exit 0
fi
command -v python3 >/dev/null || { echo "setup: python3 (with pip) is required to fetch MuJoCo" >&2; exit 1; }
mkdir -p .mujoco/wheel "$LIB_DIR"
if [ ! -f ".mujoco/wheel/$WHEEL" ]; then
  echo "setup: downloading the mujoco==3.17.0 wheel"
  python3 -m pip download --quiet --no-deps --only-binary=:all: \
    --python-version 3.11 --implementation cp --abi cp311 \
    --platform manylinux_2_28_x86_64 mujoco==3.17.0 -d .mujoco/wheel
fi
echo "$SHA256  .mujoco/wheel/$WHEEL" | sha256sum --check --quiet - \
  || { echo "setup: sha256 mismatch for $WHEEL" >&2; rm -f ".mujoco/wheel/$WHEEL"; exit 1; }
python3 - "$LIB_DIR" ".mujoco/wheel/$WHEEL" <<'PY'
import sys, zipfile, os
out, wheel = sys.argv[1], sys.argv[2]
with zipfile.ZipFile(wheel) as z:
    data = z.read("mujoco/libmujoco.so.3.17.0")
with open(os.path.join(out, "libmujoco.so.3.17.0"), "wb") as f:
    f.write(data)
PY
ln -sf libmujoco.so.3.17.0 "$LIB_DIR/libmujoco.so"
echo "setup: MuJoCo 3.17.0 runtime in $LIB_DIR"
