#!/usr/bin/env bash
# The SAC update step of ntk_sac (bench_sac's BM_Update, the median of its 5 repetitions) against
# PyTorch's (bench/pytorch_sac_update.py, pytorch_sac's update), side by side: ROUNDS rounds, each
# timing ntk_sac then PyTorch at both shapes (1024 x 2 / batch 1024 / 2 threads and 256 x 2 /
# batch 256 / 1 thread), so that a busy spell of a shared machine hits both sides. Prints each
# round's medians, ratio and load, then the median ratio.
# Usage: bench/compare_pytorch.sh [ROUNDS] (needs `scripts/build.sh benchmarks` and python3-torch;
# PYTORCH_BENCH=<script> times another PyTorch script taking --hidden --batch --threads)
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
# Installed, bench_sac is beside this script; in the source tree, in the workspace's devel space.
if [ -x "$here/bench_sac" ]; then bench=$here/bench_sac; else
  bench=${NTK_SAC_WS:-$here/../build/ws}/devel/lib/ntk_sac/bench_sac
fi
torch_bench=${PYTORCH_BENCH:-$here/pytorch_sac_update.py}
rounds=${1:-3}
[ -x "$bench" ] || { echo "compare_pytorch.sh: $bench not built (scripts/build.sh benchmarks)" >&2; exit 1; }
/usr/bin/python3 -c "import torch" 2>/dev/null || { echo "compare_pytorch.sh: no PyTorch (apt-get install python3-torch)" >&2; exit 1; }

ours() {  # hidden batch threads -> median ms of BM_Update (critics on one thread each if 2)
  local parallel=$(( $3 > 1 ? 1 : 0 ))
  "$bench" --benchmark_filter="BM_Update/hidden:$1/batch:$2/threads:$3/parallel:$parallel/" \
    2>/dev/null |
    awk '/_median/ { v = $2; if ($3 == "us") v /= 1000; print v }'
}
theirs() {  # hidden batch threads -> median ms of PyTorch's step, in its fastest settings here
  # glibc otherwise returns PyTorch's large blocks to the OS at every step (about 2x slower); with
  # 2 threads, OpenBLAS's OpenMP build (one thread pool with PyTorch's, not two spinning); and
  # OpenBLAS's own choice of kernels (a preset core type can select narrower ones).
  local blas=${LD_LIBRARY_PATH:-}
  if [ "$3" -gt 1 ] && [ -d /usr/lib/x86_64-linux-gnu/openblas-openmp ]; then
    blas=/usr/lib/x86_64-linux-gnu/openblas-openmp
  fi
  env -u OPENBLAS_CORETYPE -u OPENBLAS_L2_SIZE LD_LIBRARY_PATH="$blas" \
    GLIBC_TUNABLES=glibc.malloc.mmap_threshold=1073741824:glibc.malloc.trim_threshold=4294967296 \
    OMP_NUM_THREADS="$3" OPENBLAS_NUM_THREADS="$3" \
    /usr/bin/python3 "$torch_bench" --hidden "$1" --batch "$2" --threads "$3" 2>/dev/null |
    sed -n 's/.*SAC step median \([0-9.]*\) ms.*/\1/p'
}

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
