#!/usr/bin/env bash
# The SAC update step of ntk_sac against the PyTorch anchor (../shared/bench/pytorch_anchor.sh),
# side by side: ROUNDS rounds, each timing ntk_sac then PyTorch at both shapes of issue 4
# (1024 x 2 / batch 1024 / 2 threads and 256 x 2 / batch 256 / 1 thread), so that a busy spell of
# the shared machine hits both sides. Prints each round's medians and ratio, then the median ratio.
# Usage: bench/compare_pytorch.sh [ROUNDS] (needs `scripts/build.sh benchmarks` and python3-torch)
set -euo pipefail
repo=$(cd "$(dirname "$0")/.." && pwd)
ws=${NTK_SAC_WS:-$repo/build/ws}
bench=$ws/devel/lib/ntk_sac/bench_sac
anchor=${PYTORCH_ANCHOR:-$repo/../shared/bench/pytorch_anchor.sh}
rounds=${1:-3}
[ -x "$bench" ] || { echo "compare_pytorch.sh: $bench not built (scripts/build.sh benchmarks)" >&2; exit 1; }
[ -x "$anchor" ] || { echo "compare_pytorch.sh: no anchor at $anchor (set PYTORCH_ANCHOR)" >&2; exit 1; }

ours() {  # hidden batch threads -> median ms of BM_Update (critics on one thread each if 2)
  local parallel=$(( $3 > 1 ? 1 : 0 ))
  "$bench" --benchmark_filter="BM_Update/hidden:$1/batch:$2/threads:$3/parallel:$parallel/" \
    --benchmark_repetitions=3 --benchmark_report_aggregates_only=true 2>/dev/null |
    awk '/_median/ { v = $2; if ($3 == "us") v /= 1000; print v }'
}
theirs() { "$anchor" "$1" "$2" "$3" 2>/dev/null | sed -n 's/.*SAC step median \([0-9.]*\) ms.*/\1/p'; }

declare -A ratios
for r in $(seq 1 "$rounds"); do
  for shape in "1024 1024 2" "256 256 1"; do
    set -- $shape
    a=$(ours "$@"); b=$(theirs "$@")
    ratio=$(awk -v a="$a" -v b="$b" 'BEGIN { printf "%.3f", a / b }')
    ratios[$1]+="$ratio "
    printf 'round %d  %4s x 2 / batch %4s / %s thread(s): ntk_sac %8.2f ms  PyTorch %8.2f ms  ratio %s  (load %s)\n' \
      "$r" "$1" "$2" "$3" "$a" "$b" "$ratio" "$(cut -d' ' -f1 /proc/loadavg)"
  done
done
for h in 1024 256; do
  echo "median ratio $h: $(tr ' ' '\n' <<<"${ratios[$h]}" | grep . | sort -n | awk '{ v[NR] = $1 } END { printf "%.3f\n", (v[int((NR + 1) / 2)] + v[int(NR / 2) + 1]) / 2 }')"
done
