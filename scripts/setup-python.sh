#!/usr/bin/env bash
# Creates the project-local Python virtual environment `.venv` (git-ignored) with a pinned
# `rosbags`, the independent writer and reader that the bag tests (tests/bags.rs) compare
# against. Idempotent: returns at once when the pinned version is already installed.
set -euo pipefail
cd "$(dirname "$0")/.."
ROSBAGS_VERSION=0.11.9
VENV=.venv
PY="$VENV/bin/python"
if [ -x "$PY" ] && [ "$("$PY" -c 'import importlib.metadata as m; print(m.version("rosbags"))' 2>/dev/null)" = "$ROSBAGS_VERSION" ]; then
  exit 0
fi
command -v python3 >/dev/null || { echo "setup-python: python3 is required" >&2; exit 1; }
if [ ! -x "$PY" ]; then
  echo "setup-python: creating $VENV"
  python3 -m venv "$VENV"
fi
echo "setup-python: installing rosbags==$ROSBAGS_VERSION into $VENV"
"$PY" -m pip install --quiet --disable-pip-version-check "rosbags==$ROSBAGS_VERSION"
echo "setup-python: rosbags $ROSBAGS_VERSION in $VENV"
