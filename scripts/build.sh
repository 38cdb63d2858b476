#!/usr/bin/env bash
# Builds ntk_sac in Release in a catkin workspace at build/ws (or $NTK_SAC_WS), tests included.
# Usage: scripts/build.sh [--sanitize] [make targets...]   (default: all; e.g. scripts/build.sh tests
# benchmarks). --sanitize: with AddressSanitizer and UndefinedBehaviorSanitizer (RelWithDebInfo) in
# a workspace of its own, build/ws_asan (or $NTK_SAC_WS with _asan appended).
set -euo pipefail
repo=$(cd "$(dirname "$0")/.." && pwd)
ws=${NTK_SAC_WS:-$repo/build/ws}
build_type=(-DCMAKE_BUILD_TYPE=Release)
if [ "${1:-}" = --sanitize ]; then
  shift
  ws=${ws}_asan
  build_type=(-DCMAKE_BUILD_TYPE=RelWithDebInfo -DNTK_SAC_SANITIZE=ON)
fi
# Debian's catkin needs Debian's python3 first on PATH (see docs/ros_on_debian.md).
export PATH=/usr/bin:$PATH
mkdir -p "$ws/src"
# The package in the workspace is a directory of links to the repository's entries, all but build/
# and runs/. A link to the repository itself would contain the workspace again (build/ws/src/
# ntk_sac/build/ws/...), and `roslaunch ntk_sac x.launch`, whose search walks the package
# following links, would stop with "multiple files named [x.launch]".
pkg=$ws/src/ntk_sac
if [ -L "$pkg" ]; then rm "$pkg"; fi  # a package that is one link to the repository: see above
mkdir -p "$pkg"
for entry in "$repo"/* "$repo"/.clang-format; do
  case "$(basename "$entry")" in build | runs) continue ;; esac
  ln -sfn "$entry" "$pkg/$(basename "$entry")"
done
find "$pkg" -maxdepth 1 -xtype l -delete  # entries the repository no longer has
[ -e "$ws/src/CMakeLists.txt" ] || ln -s /usr/share/catkin/cmake/toplevel.cmake "$ws/src/CMakeLists.txt"
cd "$ws"
jobs=${NTK_SAC_JOBS:-$(nproc)}
if [ ! -f build/Makefile ]; then
  mkdir -p build
  (cd build && cmake ../src -DCATKIN_DEVEL_PREFIX="$ws/devel" -DCMAKE_INSTALL_PREFIX="$ws/install" \
    "${build_type[@]}" -DPYTHON_EXECUTABLE=/usr/bin/python3 \
    -DPython3_EXECUTABLE=/usr/bin/python3 -DCATKIN_ENABLE_TESTING=ON >/dev/null)
fi
targets=("$@"); [ ${#targets[@]} -gt 0 ] || targets=(all)
# Re-checks the source globs first, so that new files and test folders are picked up.
make -C build --no-print-directory cmake_check_build_system >/dev/null
make -C build -j"$jobs" --no-print-directory "${targets[@]}"
echo "build: $ws/devel/lib/ntk_sac/ntk_sac"
