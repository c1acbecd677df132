#!/usr/bin/env bash
# `palpate bag export` against Python `rosbags` reading and deserialising the same topic,
# whole process, alternated, on ROS 1 bags of N JointState messages (23 joints) written by
# rosbags uncompressed, with lz4 chunks and with bz2 chunks (scripts/bench_bag_write.py).
# Prints wall and CPU time of each and the ratio of the medians.
# Usage: scripts/bench-bag-export.sh [N] [REPEATS] (defaults 20000 and 5). Needs the build of
# `make demo` and the test venv (`make test` makes both); BIN=PATH times another palpate binary.
set -euo pipefail
cd "$(dirname "$0")/.."
N=${1:-20000}
REPEATS=${2:-5}
BIN=${BIN:-target/debug/palpate}
PY=.venv/bin/python
TMP=$(mktemp -d)
trap 'rm -rf "$TMP"' EXIT
median() { sort -g | awk '{a[NR]=$1} END {print (NR % 2) ? a[(NR+1)/2] : (a[NR/2]+a[NR/2+1])/2}'; }
for c in none lz4 bz2; do
  "$PY" scripts/bench_bag_write.py "$TMP/$c.bag" "$N" "$c"
  : > "$TMP/p"; : > "$TMP/r"
  for _ in $(seq "$REPEATS"); do
    /usr/bin/time -f "%e %U %S %M" -o "$TMP/t" "$BIN" bag export "$TMP/$c.bag" --topic /joint_states \
      --format parquet --out "$TMP/out.parquet" 2> /dev/null
    cat "$TMP/t" >> "$TMP/p"
    /usr/bin/time -f "%e %U %S %M" -o "$TMP/t" "$PY" scripts/bench_bag_read.py "$TMP/$c.bag" /joint_states > /dev/null
    cat "$TMP/t" >> "$TMP/r"
  done
  pw=$(cut -d' ' -f1 "$TMP/p" | median); pc=$(awk '{print $2+$3}' "$TMP/p" | median)
  rw=$(cut -d' ' -f1 "$TMP/r" | median); rc=$(awk '{print $2+$3}' "$TMP/r" | median)
  pm=$(cut -d' ' -f4 "$TMP/p" | median)
  size=$(du -m "$TMP/$c.bag" | cut -f1)
  awk -v c="$c" -v n="$N" -v s="$size" -v pw="$pw" -v pc="$pc" -v rw="$rw" -v rc="$rc" -v pm="$pm" 'BEGIN {
    printf "%s (%d messages, %d MB): palpate %.2f s wall, %.2f s CPU, %d MB peak; rosbags %.2f s wall, %.2f s CPU; %.1fx faster\n",
      c, n, s, pw, pc, pm / 1024, rw, rc, rw / pw }'
done
