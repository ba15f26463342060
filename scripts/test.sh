#!/usr/bin/env bash
# The whole test suite, as CI runs it (.ci/run calls exactly this):
#   1. installs the missing Debian packages (scripts/install-deps.sh);
#   2. builds with g++ and warnings as errors, runs every test label within its budget;
#   3. builds with clang, AddressSanitizer and UndefinedBehaviorSanitizer, runs them again,
#      and the libFuzzer targets (label fuzz) for a fixed number of runs each.
# Build trees go to build/ci-gcc and build/ci-clang-asan (override with GONIO_BUILD_ROOT).
set -euo pipefail

root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build_root="${GONIO_BUILD_ROOT:-$root/build}"
jobs="$(nproc)"

# Time budget of each test label, in seconds, for the whole label on this machine (2 cores).
# A label that runs past its budget fails the suite: grow the budget on purpose, not by drift.
declare -A budget=([unit]=300 [sim]=900 [fuzz]=300)
labels=(unit sim)

bash "$root/scripts/install-deps.sh"

run_labels() {
  local dir="$1"; shift
  for label in "$@"; do
    local start=$SECONDS
    echo "== ctest -L $label in $dir (budget ${budget[$label]} s)"
    if ! timeout --kill-after=30 "${budget[$label]}" \
        ctest --test-dir "$dir" -L "^${label}\$" -j "$jobs" --output-on-failure --no-tests=error; then
      echo "test.sh: label $label failed or ran past its budget of ${budget[$label]} s in $dir" >&2
      exit 1
    fi
    echo "== label $label: $((SECONDS - start)) s of ${budget[$label]} s"
  done
}

build() {
  local dir="$1"; shift
  cmake -S "$root" -B "$dir" -G Ninja -DGONIO_WERROR=ON "$@"
  cmake --build "$dir" -j "$jobs"
}

echo "== g++, -Werror"
build "$build_root/ci-gcc" -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_C_COMPILER=gcc -DCMAKE_CXX_COMPILER=g++
run_labels "$build_root/ci-gcc" "${labels[@]}"

echo "== clang, AddressSanitizer + UndefinedBehaviorSanitizer, -Werror"
export ASAN_OPTIONS="detect_leaks=1:abort_on_error=1:strict_string_checks=1"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"
# -O1, as the sanitizers' documentation advises: -O0 makes the Ceres fits ten times slower.
build "$build_root/ci-clang-asan" -DCMAKE_BUILD_TYPE=Debug -DCMAKE_CXX_FLAGS_DEBUG="-g -O1" -DGONIO_SANITIZE=ON \
  -DGONIO_BUILD_BENCH=OFF -DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++
# The fuzz targets (fuzz/) exist only in this build.
run_labels "$build_root/ci-clang-asan" "${labels[@]}" fuzz

echo "test.sh: all labels passed in both builds"
