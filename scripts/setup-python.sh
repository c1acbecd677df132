#!/usr/bin/env bash
# Creates the project-local Python virtual environment `.venv` (git-ignored) with the pinned
# packages of scripts/requirements-test.txt: the independent implementations the tests
# compare against (rosbags for bags, websockets as a Foxglove live client). Idempotent:
# returns at once when the venv already holds exactly these pins.
set -euo pipefail
cd "$(dirname "$0")/.."
REQS=scripts/requirements-test.txt
VENV=.venv
PY="$VENV/bin/python"
STAMP="$VENV/.palpate-requirements"
if [ -x "$PY" ] && [ -f "$STAMP" ] && cmp -s "$REQS" "$STAMP"; then
  exit 0
fi
command -v python3 >/dev/null || { echo "setup-python: python3 is required" >&2; exit 1; }
if [ ! -x "$PY" ]; then
  echo "setup-python: creating $VENV"
  python3 -m venv "$VENV"
fi
echo "setup-python: installing $(grep -v '^#' "$REQS" | tr '\n' ' ')into $VENV"
"$PY" -m pip install --quiet --disable-pip-version-check -r "$REQS"
cp "$REQS" "$STAMP"
echo "setup-python: test packages in $VENV"
