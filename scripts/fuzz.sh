#!/usr/bin/env bash
# Builds the libFuzzer targets of test/fuzz/ (Debian's clang, -fsanitize=fuzzer,address,undefined)
# and runs each for SECONDS (default 60) from its seed corpus, then replays every saved crash
# input in test/fuzz/crashes/<target>/ as a regression (each must now be refused cleanly).
# Usage: scripts/fuzz.sh [SECONDS]   (0: build and replay only). Needs the Release build of
# scripts/build.sh in $NTK_SAC_WS (its libraries and generated message headers).
#
# Only the readers under test are compiled with the fuzzer's instrumentation and the sanitizers;
# the rest of the package is linked from the Release libraries (not instrumented, so a bug there
# shows only as a crash). The allocation counter (src/support/allocation_counter.cpp) is never
# linked: its malloc replacement and ASAN's cannot both be in one program.
set -euo pipefail
repo=$(cd "$(dirname "$0")/.." && pwd)
ws=${NTK_SAC_WS:-$repo/build/ws}
seconds=${1:-60}
out=$ws/fuzz
lib=$ws/devel/lib
command -v clang++ >/dev/null || { echo "fuzz: clang++ missing (scripts/install_deps.sh)" >&2; exit 2; }
[ -f "$lib/libntk_sac_bag.so" ] && [ -f "$lib/libntk_sac_study.so" ] ||
  { echo "fuzz: build the package first (scripts/build.sh)" >&2; exit 2; }
mkdir -p "$out"

flags=(-std=c++17 -g -O1 -march=native "-fsanitize=fuzzer,address,undefined"
  -fno-sanitize-recover=undefined -I"$repo/include" -I"$ws/devel/include" -isystem /usr/include/eigen3
  -DNTK_SAC_SOURCE_CONFIG_DIR="\"$repo/config\"")
# Debian's ROS headers outside /usr/include proper (rosbag's pluginlib, class_loader, ...).
for d in pluginlib class_loader ament_index_cpp rcpputils rcutils xmlrpcpp; do flags+=(-isystem "/usr/include/$d"); done
links=(-L"$lib" "-Wl,-rpath,$lib")
# target: the sources under test (instrumented), then the libraries for the rest.
declare -A sources=(
  [safetensors]="src/nn/safetensors.cpp src/support/files.cpp src/sac/critic.cpp"
  [bag]="src/bag/transition_bag.cpp src/support/files.cpp"
  [config]="src/pretrain/pretrainer.cpp src/sac/settings.cpp src/support/files.cpp"
  [study]="src/study/study.cpp src/support/files.cpp")
declare -A libraries=(
  [safetensors]="-lntk_sac_sac -lntk_sac_ntk -lntk_sac_tasks -lntk_sac_nn -lntk_sac_support"
  [bag]="-lntk_sac_pretrain -lntk_sac_sac -lntk_sac_ntk -lntk_sac_tasks -lntk_sac_nn -lntk_sac_support -lrosbag_storage
         -lroscpp_serialization -lrostime -lcpp_common -lconsole_bridge"
  [config]="-lntk_sac_pretrain -lntk_sac_sac -lntk_sac_ntk -lntk_sac_tasks -lntk_sac_nn -lntk_sac_support -lyaml-cpp"
  [study]="-lntk_sac_study -lntk_sac_sac -lntk_sac_ntk -lntk_sac_tasks -lntk_sac_nn -lntk_sac_support -lyaml-cpp")
targets=(safetensors bag config study)

# True when BIN is missing or older than any of the files after it. (No `ls -t | head` here: under
# pipefail, head closing the pipe early kills ls with SIGPIPE once the listing outgrows a pipe write,
# as it does in a clone with a long path.)
stale() {
  local bin=$1 f
  shift
  [ -x "$bin" ] || return 0
  for f in "$@"; do [ "$f" -nt "$bin" ] && return 0; done
  return 1
}

jobs=${NTK_SAC_JOBS:-$(nproc)}
for t in "${targets[@]}"; do
  bin=$out/fuzz_$t
  srcs=("$repo/test/fuzz/fuzz_$t.cpp")
  for s in ${sources[$t]}; do srcs+=("$repo/$s"); done
  if stale "$bin" "${srcs[@]}" "$repo"/include/ntk_sac/*/*.h "$lib"/*.so; then
    echo "== build fuzz_$t"
    while [ "$(jobs -pr | wc -l)" -ge "$jobs" ]; do wait -n; done
    # shellcheck disable=SC2086
    clang++ "${flags[@]}" "${srcs[@]}" -o "$bin" "${links[@]}" ${libraries[$t]} -lpthread &
  fi
done
while [ "$(jobs -pr | wc -l)" -gt 0 ]; do wait -n || { echo "fuzz: a build failed" >&2; exit 1; }; done

export ASAN_OPTIONS=detect_leaks=0:allocator_may_return_null=0 UBSAN_OPTIONS=print_stacktrace=1
status=0
for t in "${targets[@]}"; do
  bin=$out/fuzz_$t
  crashes=$repo/test/fuzz/crashes/$t
  if [ -d "$crashes" ] && [ -n "$(ls -A "$crashes")" ]; then
    echo "== replay test/fuzz/crashes/$t ($(ls "$crashes" | wc -l) inputs)"
    "$bin" -runs=0 "$crashes"/* >"$out/replay_$t.log" 2>&1 || { echo "fuzz: a saved crash of $t fails again (see $out/replay_$t.log)"; status=1; }
  fi
  [ "$seconds" -gt 0 ] || continue
  echo "== fuzz_$t for $seconds s"
  corpus=$out/corpus_$t
  mkdir -p "$corpus" "$out/findings_$t"
  max_len=65536
  [ "$t" = bag ] && max_len=262144  # the pixel bag seed (16x16 frames) is 149 KB
  if "$bin" -max_total_time="$seconds" -max_len="$max_len" -rss_limit_mb=3072 -timeout=20 \
    -artifact_prefix="$out/findings_$t/" -print_final_stats=1 \
    "$corpus" "$repo/test/fuzz/seeds/$t" >"$out/fuzz_$t.log" 2>&1; then
    grep -E "stat::number_of_executed_units|cov:" "$out/fuzz_$t.log" | tail -2
  else
    echo "fuzz: fuzz_$t found a problem: $(ls "$out/findings_$t") (log $out/fuzz_$t.log);" \
      "after the fix, copy the input to test/fuzz/crashes/$t/"
    status=1
  fi
done
exit $status
