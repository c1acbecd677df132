#!/usr/bin/env bash
# Real-time factor of `palpate run exp1` without and with `--live` and one connected client
# (tests/fixtures/live_client.py, reading everything it is sent), interleaved, and the
# messages per second that client received. Usage: scripts/bench-live.sh [SECONDS] [REPEATS]
# (defaults 20 and 2). Needs the build of `make demo` and the test venv (`make test` makes both).
set -euo pipefail
cd "$(dirname "$0")/.."
SECS=${1:-20}
REPEATS=${2:-2}
BIN=target/debug/palpate
PY=.venv/bin/python
TMP=$(mktemp -d)
trap 'rm -rf "$TMP"' EXIT
rtf() { "$PY" -c 'import json,sys; print("%.2f" % json.load(sys.stdin)["real_time_factor"])'; }
for i in $(seq "$REPEATS"); do
  plain=$("$BIN" run exp1 --seed 0 --duration "$SECS" --quiet --json --out "$TMP/plain.mcap" | rtf)
  "$BIN" run exp1 --seed 0 --duration "$SECS" --quiet --json --out "$TMP/live.mcap" \
    --live --live-port 0 --live-wait 30 > "$TMP/run.out" &
  run=$!
  until grep -q '^live: ' "$TMP/run.out" 2>/dev/null; do sleep 0.05; done
  url=$(sed -n 's/^live: //p' "$TMP/run.out")
  "$PY" tests/fixtures/live_client.py "$url" "$TMP/recv.bin" \
    --topics /palpate/step,/palpate/stats,/tf,/scene,/tactile/cloud,/tactile/contacts,/log \
    --timeout 600 > "$TMP/client.json" &
  client=$!
  wait "$run"
  live=$(sed '1d' "$TMP/run.out" | rtf)
  wait "$client"
  rate=$("$PY" -c 'import json,sys; d=json.load(open(sys.argv[1])); print("%.0f msg/s, %d messages" % (d["messages_per_s"], d["messages"]))' "$TMP/client.json")
  echo "run $i: exp1 ${SECS} s: real-time factor ${plain}x without --live, ${live}x with --live and one client (${rate})"
done
