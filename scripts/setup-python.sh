#!/usr/bin/env bash
# Creates the project-local Python virtual environment `.venv` (git-ignored) with the pinned
# independent references that the tests compare against: `rosbags`, the writer and reader of
# the bag tests (tests/bags.rs), and `scipy` (with `numpy`), whose `ConvexHull` (Qhull) is
# the triangulated-hull reference of the GWS tests (tests/gws_reference.rs). Idempotent:
# returns at once when the pinned versions are already installed.
set -euo pipefail
cd "$(dirname "$0")/.."
ROSBAGS_VERSION=0.11.9
NUMPY_VERSION=2.4.6
SCIPY_VERSION=1.17.1
VENV=.venv
PY="$VENV/bin/python"
installed() {
  "$PY" -c 'import importlib.metadata as m, sys; print(" ".join(m.version(p) for p in sys.argv[1:]))' \
    rosbags numpy scipy 2>/dev/null
}
if [ -x "$PY" ] && [ "$(installed)" = "$ROSBAGS_VERSION $NUMPY_VERSION $SCIPY_VERSION" ]; then
  exit 0
fi
command -v python3 >/dev/null || { echo "setup-python: python3 is required" >&2; exit 1; }
if [ ! -x "$PY" ]; then
  echo "setup-python: creating $VENV"
  python3 -m venv "$VENV"
fi
echo "setup-python: installing rosbags==$ROSBAGS_VERSION numpy==$NUMPY_VERSION scipy==$SCIPY_VERSION into $VENV"
"$PY" -m pip install --quiet --disable-pip-version-check \
  "rosbags==$ROSBAGS_VERSION" "numpy==$NUMPY_VERSION" "scipy==$SCIPY_VERSION"
echo "setup-python: rosbags $ROSBAGS_VERSION, numpy $NUMPY_VERSION, scipy $SCIPY_VERSION in $VENV"
