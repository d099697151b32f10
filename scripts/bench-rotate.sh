#!/usr/bin/env bash
# Frame times of several ADFs on a noisy machine: runs `vkadf bench` RUNS times with the inputs
# in rotating order (each run alternates its inputs frame by frame), then prints per input the
# fastest frame, the median over runs of each run's fastest frame and of each run's median,
# those against the first input's, and the median of each run's own ratio of medians to the
# first input's: the figure least moved by the machine's slow spells.
#
#   scripts/bench-rotate.sh A.adf B.adf [C.adf ...]
#
# Environment: BUILD (default build), RUNS (default 12), FRAMES (timed frames per run, default
# 10), SIZE (default 512x512). Needs jq.
set -euo pipefail
cd "$(dirname "$0")/.."
[ $# -ge 2 ] || { echo "usage: scripts/bench-rotate.sh A.adf B.adf [C.adf ...]" >&2; exit 2; }
command -v jq >/dev/null || { echo "bench-rotate: needs jq (apt-get install jq)" >&2; exit 1; }
vkadf=${BUILD:-build}/vkadf
[ -x "$vkadf" ] || { echo "bench-rotate: no $vkadf: build first (scripts/build.sh) or set BUILD" >&2; exit 1; }
runs=${RUNS:-12}
inputs=("$@")
n=${#inputs[@]}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

for ((r = 0; r < runs; ++r)); do
  order=()
  for ((i = 0; i < n; ++i)); do order+=("${inputs[$(((i + r) % n))]}"); done
  "$vkadf" bench "${order[@]}" --frames "${FRAMES:-10}" --size "${SIZE:-512x512}" --json "$work/run.json" >/dev/null 2>&1
  # One line per input: its position in the command line, then min and median.
  for ((i = 0; i < n; ++i)); do
    jq -r --argjson i "$i" --argjson k "$(((i + r) % n))" '"\($k) \(.modes[$i].min_ms) \(.modes[$i].median_ms)"' \
      "$work/run.json" >> "$work/all.txt"
  done
  echo "bench-rotate: run $((r + 1))/$runs" >&2
done

echo "| input | fastest ms | median of fastest ms | median of medians ms | ratio (of fastest) | ratio (of medians) | median of the runs' ratios |"
echo "|---|---:|---:|---:|---:|---:|---:|"
for ((k = 0; k < n; ++k)); do
  grep "^$k " "$work/all.txt" | cut -d' ' -f2- > "$work/$k.txt"
done
median() { sort -g | awk '{ v[NR] = $1 } END { print (NR % 2) ? v[(NR + 1) / 2] : (v[NR / 2] + v[NR / 2 + 1]) / 2 }'; }
base_min=$(cut -d' ' -f1 "$work/0.txt" | median)
base_med=$(cut -d' ' -f2 "$work/0.txt" | median)
for ((k = 0; k < n; ++k)); do
  fastest=$(cut -d' ' -f1 "$work/$k.txt" | sort -g | head -1)
  mmin=$(cut -d' ' -f1 "$work/$k.txt" | median)
  mmed=$(cut -d' ' -f2 "$work/$k.txt" | median)
  # Within a run the inputs' frames alternate (vkadf bench), so each run's own ratio of medians
  # is the figure least moved by the machine's slow spells.
  mratio=$(paste -d' ' "$work/$k.txt" "$work/0.txt" | awk '{ print $2 / $4 }' | median)
  awk -v name="${inputs[$k]}" -v f="$fastest" -v a="$mmin" -v b="$mmed" -v a0="$base_min" -v b0="$base_med" -v r="$mratio" \
    'BEGIN { printf "| %s | %.2f | %.2f | %.2f | %.3f | %.3f | %.3f |\n", name, f, a, b, a / a0, b / b0, r }'
done
echo
echo "($runs runs of \`vkadf bench\`, inputs in rotating order, ${FRAMES:-10} frames each at ${SIZE:-512x512})"
