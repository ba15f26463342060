#!/usr/bin/env bash
# Installs the Debian 12 packages gonio needs, and only those that are missing, with sudo
# when not run as root. Debian's packages only; nothing else is downloaded.
#
#   bash scripts/install-deps.sh [--for run|test] [--log FILE]
#
#   --for run    what building and running the programs needs (scripts/demo.sh)
#   --for test   that, and what the tests and benchmarks need: clang and its sanitizer
#                runtime, GoogleTest, mbpoll, umockdev, scipy (the default)
#   --log FILE   where the package manager's output goes (default: a file in the build
#                folder, named in the one line this prints)
set -euo pipefail

root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
purpose=test
log="$root/build/logs/install-deps.log"
while [ $# -gt 0 ]; do
  case "$1" in
    --for) purpose="${2:?--for needs run or test}"; shift 2 ;;
    --log) log="${2:?--log needs a file}"; shift 2 ;;
    *) echo "install-deps: unknown argument '$1' (use --for run|test, --log FILE)" >&2; exit 2 ;;
  esac
done
case "$purpose" in run | test) ;; *) echo "install-deps: --for $purpose: must be run or test" >&2; exit 2 ;; esac

run_packages=(
  # toolchain
  build-essential cmake ninja-build pkg-config
  # libraries the product links
  libmodbus-dev libserialport-dev libceres-dev libeigen3-dev libusb-1.0-0-dev
  # OpenCV's split packages (the libopencv-dev meta package pulls contrib, dnn, highgui...)
  libopencv-core-dev libopencv-imgproc-dev libopencv-imgcodecs-dev libopencv-calib3d-dev
  # GenICam XML and its zipped form; libpng for the PNG files (common/png.h) and zlib;
  # Nettle's SHA-256
  libpugixml-dev libzip-dev libpng-dev zlib1g-dev nettle-dev
  # the durable store (SQLite)
  libsqlite3-dev
  # the daemon's HTTP API (server and client)
  libcpp-httplib-dev
  # plumbing
  libtomlplusplus-dev libcli11-dev libspdlog-dev libfmt-dev libexpected-dev nlohmann-json3-dev
  # the demo talks to gonio-sim's control socket and reads JSON with Python
  python3
)
test_packages=(
  # the sanitiser build and the fuzzers
  clang libclang-rt-14-dev
  # tests and benchmarks
  libgtest-dev libgmock-dev mbpoll libumockdev-dev umockdev
  # the scipy baseline of the fit benchmark (Debian's python3, /usr/bin/python3)
  python3-scipy python3-numpy
  # examples/nginx/goniod.conf, run in front of the API over TLS with a certificate the test
  # makes (tests/daemon/api/tls_proxy_test.cc)
  nginx-light openssl
)
packages=("${run_packages[@]}")
if [ "$purpose" = test ]; then packages+=("${test_packages[@]}"); fi

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#packages[@]} Debian packages for '$purpose' are present"
  exit 0
fi

mkdir -p "$(dirname "$log")"
sudo=()
if [ "$(id -u)" -ne 0 ]; then sudo=(sudo); fi
export DEBIAN_FRONTEND=noninteractive
start=$SECONDS
echo "install-deps: installing ${#missing[@]} Debian packages for '$purpose' (log: $log): ${missing[*]}"
if ! { "${sudo[@]}" apt-get update -qq && \
       "${sudo[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}"; } > "$log" 2>&1; then
  echo "install-deps: the package manager failed; the last lines of $log:" >&2
  tail -n 20 "$log" >&2
  exit 1
fi
echo "install-deps: installed in $((SECONDS - start)) s"
