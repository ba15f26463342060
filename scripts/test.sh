#!/usr/bin/env bash
# The whole test suite, as CI runs it (.ci/run calls exactly this):
#   1. installs the missing Debian packages (scripts/install-deps.sh --for test);
#   2. builds with g++ and warnings as errors, runs every test label within its budget;
#   3. builds with clang, AddressSanitizer and UndefinedBehaviorSanitizer, runs them again,
#      and the libFuzzer targets (label fuzz) for a fixed number of runs each.
# Each phase prints one line when it starts and one with its time when it ends; the end
# gives the install, build and test times apart. Build trees go to build/ci-gcc and
# build/ci-clang-asan (override with GONIO_BUILD_ROOT); the compilers' output is in
# build/logs/ (it is printed when a build fails).
set -euo pipefail

root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build_root="${GONIO_BUILD_ROOT:-$root/build}"
logs="$build_root/logs"
jobs="$(nproc)"
mkdir -p "$logs"

# Time budget of each test label, in seconds, for the whole label on this machine (2 cores).
# A label that runs past its budget fails the suite: grow the budget on purpose, not by drift.
declare -A budget=([unit]=300 [selection]=600 [accuracy]=300 [sim]=900 [fuzz]=300)
labels=(unit selection accuracy sim)
declare -a report=()
t_suite=$SECONDS

phase() {  # phase NAME SECONDS
  report+=("$(printf '%-40s %5d s' "$1" "$2")")
  echo "== $1: $2 s"
}

start=$SECONDS
bash "$root/scripts/install-deps.sh" --for test --log "$logs/install-deps.log"
phase "install" $((SECONDS - start))

run_labels() {
  local dir="$1" name="$2"; shift 2
  for label in "$@"; do
    local start=$SECONDS
    echo "== ctest -L $label in $dir (budget ${budget[$label]} s)"
    if ! timeout --kill-after=30 "${budget[$label]}" \
        ctest --test-dir "$dir" -L "^${label}\$" -j "$jobs" --output-on-failure --no-tests=error; then
      echo "test.sh: label $label failed or ran past its budget of ${budget[$label]} s in $dir" >&2
      exit 1
    fi
    phase "test $name, label $label (budget ${budget[$label]} s)" $((SECONDS - start))
  done
}

build() {
  local dir="$1" name="$2"; shift 2
  local start=$SECONDS log="$logs/build-$name.log"
  echo "== build $name in $dir (log: $log)"
  if ! { cmake -S "$root" -B "$dir" -G Ninja -DGONIO_WERROR=ON "$@" &&
         cmake --build "$dir" -j "$jobs"; } > "$log" 2>&1; then
    echo "test.sh: the $name build failed; its errors:" >&2
    grep -a -B2 -A12 'error\|FAILED' "$log" | head -n 200 >&2
    exit 1
  fi
  phase "build $name ($(grep -ac '^\[' "$log") steps)" $((SECONDS - start))
}

build "$build_root/ci-gcc" gcc -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_C_COMPILER=gcc -DCMAKE_CXX_COMPILER=g++
run_labels "$build_root/ci-gcc" gcc "${labels[@]}"

export ASAN_OPTIONS="detect_leaks=1:abort_on_error=1:strict_string_checks=1"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"
# -O1, as the sanitizers' documentation advises: -O0 makes the Ceres fits ten times slower.
build "$build_root/ci-clang-asan" clang-asan -DCMAKE_BUILD_TYPE=Debug \
  -DCMAKE_CXX_FLAGS_DEBUG="-g -O1" -DGONIO_SANITIZE=ON -DGONIO_BUILD_BENCH=OFF \
  -DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++
# The fuzz targets (tests/fuzz/) exist only in this build.
run_labels "$build_root/ci-clang-asan" clang-asan "${labels[@]}" fuzz

echo "test.sh: all labels passed in both builds; the times, on $jobs cores:"
printf '  %s\n' "${report[@]}"
printf '  %-40s %5d s\n' "total" $((SECONDS - t_suite))
