#!/usr/bin/env bash
# The instructions lavapipe's compiled shaders execute for a few bench frames, counted by
# callgrind: a measure of the shaders' work that, unlike a frame time, does not move with the
# load of a shared machine. Compare builds with it (docs/benchmarks.md, "Shader work").
#
#   scripts/shader-work.sh IN.adf [VKADF...]
#
# Runs `VKADF bench IN.adf --size SIZE --frames 4 --warmup 1 --batch 1 $BENCH_ARGS` under
# callgrind for each vkadf binary given (default build/vkadf) and prints, per binary, the
# instructions executed in code without a symbol (the JIT-compiled shaders) in millions.
# Environment: SIZE (default 128x128; the count grows with the pixels), BENCH_ARGS (more bench
# options, e.g. "--camera orbit:30,35,0.9 --effects"); QUERY_POINTS=P.samples.bin counts the GPU
# query instead (`VKADF query IN.adf --points P --gpu`: a 4,096-point warm-up and the points).
# Needs valgrind (apt-get install valgrind); each run takes a minute or two.
set -euo pipefail
[ $# -ge 1 ] || { echo "usage: scripts/shader-work.sh IN.adf [VKADF...]" >&2; exit 2; }
input=$1; shift
binaries=("$@")
[ ${#binaries[@]} -gt 0 ] || binaries=(build/vkadf)
command -v valgrind >/dev/null || { echo "shader-work: needs valgrind (apt-get install valgrind)" >&2; exit 1; }
[ -f "$input" ] || { echo "shader-work: no '$input'" >&2; exit 1; }
read -r -a extra <<< "${BENCH_ARGS:-}"
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
for bin in "${binaries[@]}"; do
  [ -x "$bin" ] || { echo "shader-work: '$bin' is not an executable" >&2; exit 1; }
  out="$work/callgrind.out"
  if [ -n "${QUERY_POINTS:-}" ]; then
    job=(query "$input" --points "$QUERY_POINTS" --gpu)
  else
    job=(bench "$input" --size "${SIZE:-128x128}" --frames 4 --warmup 1 --batch 1 "${extra[@]}")
  fi
  valgrind --tool=callgrind --callgrind-out-file="$out" --dump-instr=no "$bin" "${job[@]}" > "$work/bench.log" 2>&1 ||
    { cat "$work/bench.log" >&2; echo "shader-work: $bin ${job[0]} failed" >&2; exit 1; }
  # JIT code has no object file: callgrind names it [???].
  callgrind_annotate --threshold=100 "$out" 2>/dev/null | grep '\[???\]' |
    awk -v bin="$bin" '{ gsub(",", "", $1); s += $1 } END { printf "%s: %.1f M shader instructions\n", bin, s / 1e6 }'
done
