#!/usr/bin/env bash
# The SAC update step with FFN's Fourier-feature networks at walker_run's widths (critic heads LFF
# 1200 on obs 24 + action 6, actor LFF 960 on obs 24, then 1024 x 2; batch 1024): ntk_sac's
# (bench_sac's BM_UpdateFourier, the median of its 5 repetitions) against PyTorch's
# (bench/pytorch_sac_update.py --fourier), side by side. ROUNDS rounds, each timing ntk_sac then
# PyTorch at 2 threads (critics on one thread each) and at 1 thread, so that a busy spell of a
# shared machine hits both sides. Prints each round's medians, ratio and load, then the median
# ratio per thread count.
# Usage: bench/compare_pytorch_fourier.sh [ROUNDS] (needs `scripts/build.sh benchmarks` and
# python3-torch)
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
if [ -x "$here/bench_sac" ]; then bench=$here/bench_sac; else
  bench=${NTK_SAC_WS:-$here/../build/ws}/devel/lib/ntk_sac/bench_sac
fi
rounds=${1:-3}
[ -x "$bench" ] || { echo "compare_pytorch_fourier.sh: $bench not built (scripts/build.sh benchmarks)" >&2; exit 1; }
/usr/bin/python3 -c "import torch" 2>/dev/null || { echo "compare_pytorch_fourier.sh: no PyTorch (apt-get install python3-torch)" >&2; exit 1; }

ours() {  # threads -> median ms of BM_UpdateFourier
  local parallel=$(( $1 > 1 ? 1 : 0 ))
  "$bench" --benchmark_filter="BM_UpdateFourier/hidden:1024/batch:1024/threads:$1/parallel:$parallel/" \
    2>/dev/null |
    awk '/_median/ { v = $2; if ($3 == "us") v /= 1000; print v }'
}
theirs() {  # threads -> median ms of PyTorch's step, in the settings compare_pytorch.sh explains
  local blas=${LD_LIBRARY_PATH:-}
  if [ "$1" -gt 1 ] && [ -d /usr/lib/x86_64-linux-gnu/openblas-openmp ]; then
    blas=/usr/lib/x86_64-linux-gnu/openblas-openmp
  fi
  env -u OPENBLAS_CORETYPE -u OPENBLAS_L2_SIZE LD_LIBRARY_PATH="$blas" \
    GLIBC_TUNABLES=glibc.malloc.mmap_threshold=1073741824:glibc.malloc.trim_threshold=4294967296 \
    OMP_NUM_THREADS="$1" OPENBLAS_NUM_THREADS="$1" \
    /usr/bin/python3 "$here/pytorch_sac_update.py" --fourier --hidden 1024 --batch 1024 \
    --threads "$1" 2>/dev/null |
    sed -n 's/.*SAC step median \([0-9.]*\) ms.*/\1/p'
}

declare -A ratios
for r in $(seq 1 "$rounds"); do
  for threads in 2 1; do
    a=$(ours "$threads"); b=$(theirs "$threads")
    ratio=$(awk -v a="$a" -v b="$b" 'BEGIN { printf "%.3f", a / b }')
    ratios[$threads]+="$ratio "
    printf 'round %d  LFF walker_run / 1024 x 2 / batch 1024 / %s thread(s): ntk_sac %8.2f ms  PyTorch %8.2f ms  ratio %s  (load %s)\n' \
      "$r" "$threads" "$a" "$b" "$ratio" "$(cut -d' ' -f1 /proc/loadavg)"
  done
done
for t in 2 1; do
  echo "median ratio $t thread(s): $(tr ' ' '\n' <<<"${ratios[$t]}" | grep . | sort -n | awk '{ v[NR] = $1 } END { printf "%.3f\n", (v[int((NR + 1) / 2)] + v[int(NR / 2) + 1]) / 2 }')"
done
