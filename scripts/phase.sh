#!/usr/bin/env bash
# Runs one phase of a make target and prints its wall time, so a slow phase shows in CI's
# output: `scripts/phase.sh NAME COMMAND [ARGS...]`. Exits with the command's status.
set -uo pipefail
name=$1
shift
start=$(date +%s.%N)
echo "==> phase $name: $*"
"$@"
status=$?
end=$(date +%s.%N)
awk -v n="$name" -v s="$start" -v e="$end" -v st="$status" \
  'BEGIN { printf "<== phase %s: %.1f s (exit %d)\n", n, e - s, st }'
exit $status
