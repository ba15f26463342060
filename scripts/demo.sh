#!/usr/bin/env bash
# The main job on the simulator (README quick start): the whole chain a lab runs, against
# gonio-sim serving a glossy material (Lambert ρ = 0.05 plus a GGX lobe k_s = 0.2, α = 0.2):
#
#   1. installs what is missing and builds gonio;
#   2. runs scripts/main-job.sh on what it built: starts gonio-sim and goniod, calibrates
#      through goniod as the operator, runs a short adaptive sweep and fits it against the
#      simulator's ground truth.
#
#   bash scripts/demo.sh [--time-scale S]     (default 20: twenty simulated seconds per second)
#
# It prints one line per step; the package manager's and the compiler's output go to files in
# build/demo/logs/, named at the end. Everything the job writes stays in $GONIO_DEMO_OUT
# (default build/demo/main-job).
set -euo pipefail

root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${GONIO_BUILD_DIR:-$root/build/demo}"
time_scale=20
if [ "${1:-}" = "--time-scale" ] && [ -n "${2:-}" ]; then time_scale="$2"; fi
logs="$build/logs"
mkdir -p "$logs"
t_all="$(date +%s.%N)"
step=0
steps=7
say() { step=$((step + 1)); echo "[$step/$steps] $*"; }

say "Debian packages"
bash "$root/scripts/install-deps.sh" --for run --log "$logs/install-deps.log" | sed 's/^/      /'

# The programs only, optimised without debug information: what a lab runs (scripts/test.sh
# builds the debug-information and sanitiser variants).
say "building gonio-sim, goniod, gonioctl, gonio-fit, gonio-hw in $build"
t_build="$(date +%s.%N)"
if ! cmake -S "$root" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Release \
    -DCMAKE_CXX_FLAGS_RELEASE="-O2 -DNDEBUG" -DGONIO_BUILD_TESTS=OFF -DGONIO_BUILD_BENCH=OFF \
    > "$logs/configure.log" 2>&1; then
  echo "      cmake failed; the last lines of $logs/configure.log:"; tail -n 20 "$logs/configure.log"; exit 1
fi
ninja -C "$build" -j "$(nproc)" gonio-sim goniod gonioctl gonio-fit gonio-hw > "$logs/build.log" 2>&1 &
ninja_pid=$!
# One line that counts the compile steps while they run (on a terminal).
while kill -0 "$ninja_pid" 2>/dev/null; do
  if [ -t 1 ]; then
    progress="$(grep -ao '^\[[0-9]*/[0-9]*\]' "$logs/build.log" | tail -n 1)"
    printf '\r      %s compile and link steps' "${progress:-[0/?]}"
  fi
  sleep 1
done
[ -t 1 ] && printf '\r\033[K'
if ! wait "$ninja_pid"; then
  echo "      the build failed; the last lines of $logs/build.log:"; tail -n 30 "$logs/build.log"; exit 1
fi
echo "      built in $(awk -v a="$t_build" -v b="$(date +%s.%N)" 'BEGIN { printf "%.0f", b - a }') s ($(grep -ac '^\[' "$logs/build.log") steps; log: $logs/build.log)"

bash "$root/scripts/main-job.sh" --bin "$build/bin" --out "${GONIO_DEMO_OUT:-$build/main-job}" \
  --time-scale "$time_scale" --first-step 3 --steps "$steps"
echo "the main job and its set-up took $(awk -v a="$t_all" -v b="$(date +%s.%N)" 'BEGIN { printf "%.0f", b - a }') s"
