#!/usr/bin/env bash
# ctest consumer_find_package: installs the current build into a fresh prefix, then configures,
# builds and runs tests/consumer against that prefix only.
# Usage: run.sh --cmake CMAKE --build BUILD_DIR --work WORK_DIR --demos DEMOS.json
#               [--generator GENERATOR] [--cxx CXX_COMPILER] [--sanitize SANITIZERS]
# --sanitize: the build's TPGMM_SANITIZE; the installed static library then needs the same
# -fsanitize flags in the consumer's link.
set -euo pipefail
cmake_bin=cmake build="" work="" demos="" generator="" cxx="" sanitize=""
while [ $# -gt 0 ]; do
  case $1 in
    --cmake) cmake_bin=$2 ;;
    --build) build=$2 ;;
    --work) work=$2 ;;
    --demos) demos=$2 ;;
    --generator) generator=$2 ;;
    --cxx) cxx=$2 ;;
    --sanitize) sanitize=$2 ;;
    *) echo "run.sh: unknown argument '$1'" >&2; exit 2 ;;
  esac
  shift 2
done
[ -n "$build" ] && [ -n "$work" ] && [ -n "$demos" ] || {
  echo "run.sh: --build, --work and --demos are required" >&2; exit 2; }
here=$(cd "$(dirname "$0")" && pwd)
prefix=$work/prefix

rm -rf "$work"
mkdir -p "$work"
echo "== cmake --install $build --prefix $prefix"
"$cmake_bin" --install "$build" --prefix "$prefix" > "$work/install.log"
test -f "$prefix/lib/cmake/tpgmm/tpgmmConfig.cmake" || {
  echo "run.sh: no tpgmmConfig.cmake under $prefix/lib/cmake/tpgmm" >&2; exit 1; }

echo "== configure and build the consumer against $prefix"
args=(-S "$here" -B "$work/build" -DCMAKE_BUILD_TYPE=Release -DCMAKE_PREFIX_PATH="$prefix"
      -DCMAKE_FIND_USE_PACKAGE_REGISTRY=OFF)
[ -n "$generator" ] && args+=(-G "$generator")
[ -n "$cxx" ] && args+=(-DCMAKE_CXX_COMPILER="$cxx")
[ -n "$sanitize" ] && args+=(-DCMAKE_CXX_FLAGS="-fsanitize=$sanitize -fno-omit-frame-pointer"
                             -DCMAKE_EXE_LINKER_FLAGS="-fsanitize=$sanitize")
"$cmake_bin" "${args[@]}"
# The package must come from the fresh prefix, not from a build tree or the system.
found=$(sed -n 's/^tpgmm_DIR:PATH=//p' "$work/build/CMakeCache.txt")
[ "$found" = "$prefix/lib/cmake/tpgmm" ] || {
  echo "run.sh: tpgmm was found in '$found', expected $prefix/lib/cmake/tpgmm" >&2; exit 1; }
"$cmake_bin" --build "$work/build"

echo "== run"
"$work/build/tpgmm_consumer" "$demos"
