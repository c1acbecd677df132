#!/usr/bin/env bash
# The robot bridge at 1 kHz over DDS on loopback: `palpate simhw` (real time) and
# `palpate run exp1 --robot builtin:allegro-kuka` as two processes for SECONDS (default 60).
# Prints the sensor-to-command latency the simulated robot measured (from publishing a
# state to receiving the Allegro command stamped with it: p50, p99, max) and the bridge's
# deadline misses (commands that left more than one period after their state arrived).
# Usage: scripts/bench-robot.sh [SECONDS] [DOMAIN]. Needs the build of `make demo`.
set -euo pipefail
cd "$(dirname "$0")/.."
SECS=${1:-60}
DOMAIN=${2:-97}
BIN=target/debug/palpate
TMP=$(mktemp -d)
trap 'rm -rf "$TMP"' EXIT
# The robot runs 5 s longer than the bridge, so the bridge never waits for a robot that is gone.
"$BIN" simhw --loopback --domain-id "$DOMAIN" --duration "$((SECS + 5))" --json > "$TMP/simhw.json" &
sim=$!
# The guard's deadline fault is lifted so that a loaded machine's misses are counted, not
# acted on.
"$BIN" run exp1 --robot builtin:allegro-kuka --loopback --domain-id "$DOMAIN" \
  --duration "$SECS" --quiet --json --out "$TMP/bridge.mcap" \
  --set safety.max_deadline_misses=1000000 > "$TMP/bridge.json"
wait "$sim"
python3 - "$TMP/simhw.json" "$TMP/bridge.json" <<'PY'
import json, sys
sim = json.load(open(sys.argv[1]))
run = json.load(open(sys.argv[2]))
lat = sim.get("latency") or {}
r = run["robot"]
print(f"bridge over {sim['steps']} simulated steps: {r['cycles']} cycles, "
      f"{r['deadline_misses']} deadline misses ({100.0 * r['deadline_misses'] / max(r['cycles'], 1):.2f} %), "
      f"{r['held_cycles']} held cycles, watchdog trips {sim['watchdog_trips']}")
if lat:
    print(f"latency state -> command: p50 {lat['p50'] * 1e3:.3f} ms, p99 {lat['p99'] * 1e3:.3f} ms, "
          f"max {lat['max'] * 1e3:.3f} ms over {lat['count']} commands")
PY
