#!/usr/bin/env bash
# The pixel encoder's forward+backward and one SAC+AE update at batch 128 on 2 threads, ntk_sac
# (`ntk_sac bench pixels --quick`) against PyTorch (bench/pytorch_pixels.py, the same
# architecture), side by side: ROUNDS rounds, each timing ntk_sac then PyTorch, so that a busy
# spell of the shared machine hits both. Prints each round's medians, ratios and load, then the
# memory: what our agent holds on the heap once warm, PyTorch's peak resident memory.
# Usage: bench/compare_pytorch_pixels.sh [ROUNDS] [REPS] (needs the ntk_sac tool and python3-torch)
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
tool=${NTK_SAC_WS:-$here/../build/ws}/devel/lib/ntk_sac/ntk_sac
rounds=${1:-3}
reps=${2:-5}
[ -x "$tool" ] || { echo "compare_pytorch_pixels.sh: $tool not built (scripts/build.sh ntk_sac)" >&2; exit 1; }
/usr/bin/python3 -c "import torch" 2>/dev/null || { echo "compare_pytorch_pixels.sh: no PyTorch (apt-get install python3-torch)" >&2; exit 1; }
blas=${LD_LIBRARY_PATH:-}  # PyTorch with OpenBLAS's OpenMP build: one thread pool, as ours
[ -d /usr/lib/x86_64-linux-gnu/openblas-openmp ] && blas=/usr/lib/x86_64-linux-gnu/openblas-openmp

for r in $(seq 1 "$rounds"); do
  ours=$("$tool" bench pixels --quick --reps "$reps")
  theirs=$(env LD_LIBRARY_PATH="$blas" OMP_NUM_THREADS=2 OPENBLAS_NUM_THREADS=2 \
    GLIBC_TUNABLES=glibc.malloc.mmap_threshold=1073741824:glibc.malloc.trim_threshold=4294967296 \
    /usr/bin/python3 "$here/pytorch_pixels.py" --threads 2 --reps "$reps")
  [ "$r" -eq 1 ] && { grep -E "peak|oneDNN" <<<"$ours"; grep encoder <<<"$theirs" | cut -d: -f1; }
  enc_a=$(sed -n 's/.*encoder fwd+bwd  batch 128  threads 2: median *\([0-9.]*\) ms.*/\1/p' <<<"$ours")
  enc_pct=$(sed -n 's/.*threads 2: median.*GFLOP, *\([0-9]*\)% of.*/\1/p' <<<"$ours")
  upd_a=$(sed -n 's/.*SAC+AE (decoder)  threads 2: median *\([0-9.]*\) ms.*/\1/p' <<<"$ours")
  enc_b=$(sed -n 's/.*encoder forward+backward median \([0-9.]*\) ms.*/\1/p' <<<"$theirs")
  upd_b=$(sed -n 's/.*SAC+AE update median \([0-9.]*\) ms.*/\1/p' <<<"$theirs")
  printf 'round %d  encoder: ntk_sac %7.1f ms (%s%% of peak)  PyTorch %7.1f ms  ratio %.3f  |  update: ntk_sac %7.1f ms  PyTorch %7.1f ms  ratio %.3f  (load %s)\n' \
    "$r" "$enc_a" "$enc_pct" "$enc_b" "$(awk -v a="$enc_a" -v b="$enc_b" 'BEGIN { print a / b }')" \
    "$upd_a" "$upd_b" "$(awk -v a="$upd_a" -v b="$upd_b" 'BEGIN { print a / b }')" \
    "$(cut -d' ' -f1 /proc/loadavg)"
  heap_a=$(sed -n 's/.*SAC+AE (decoder)  threads 2:.*agent heap \([0-9]*\) MB.*/\1/p' <<<"$ours")
  peak_b=$(sed -n 's/.*SAC+AE update median.*peak resident \([0-9]*\) MB, \([0-9]*\) MB before.*/\1 \2/p' <<<"$theirs")
  printf 'round %d  memory: ntk_sac agent %s MB on the heap  |  PyTorch peak resident %s MB, %s MB of it before the agent (torch and the encoder bench)\n' \
    "$r" "$heap_a" "${peak_b% *}" "${peak_b#* }"
done
