#!/usr/bin/env bash
# The local executor's speed-up: the same 8-task sweep (the incline, 2 s at h = 0.005, over the
# friction) with --jobs 1 and --jobs N (default 2), alternated REPEATS times (default 3) so that
# both see the same machine; prints each wall time, the medians and their ratio.
# Usage: tools/bench/sweep_speedup.sh [N] [REPEATS]   (after tools/build)
set -euo pipefail
cd "$(dirname "$0")/../.."
jobs=${1:-2}
repeats=${2:-3}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cat > "$work/spec.json" <<SPEC
{"scene": "$PWD/scenes/incline_block.json",
 "grid": {"materials.block.friction": [0.1, 0.2, 0.3, 0.4, 0.45, 0.49, 0.51, 0.6]},
 "run": {"duration": 2.0, "time_step": 0.005}}
SPEC
declare -a one many
for r in $(seq "$repeats"); do
  for j in 1 "$jobs"; do
    start=$(date +%s.%N)
    build/tumble sweep "$work/spec.json" -o "$work/out_${j}_$r" --jobs "$j" 2>/dev/null
    t=$(echo "$(date +%s.%N) - $start" | bc)
    if [ "$j" = 1 ]; then one+=("$t"); else many+=("$t"); fi
    printf 'repeat %d, --jobs %d: %.2f s\n' "$r" "$j" "$t"
  done
done
median() { printf '%s\n' "$@" | sort -g | awk '{a[NR] = $1} END {print a[int((NR + 1) / 2)]}'; }
m1=$(median "${one[@]}")
mn=$(median "${many[@]}")
printf 'median --jobs 1: %.2f s, --jobs %d: %.2f s, speed-up %.2f\n' "$m1" "$jobs" "$mn" \
  "$(echo "$m1 / $mn" | bc -l)"
