#!/usr/bin/env bash
# Installs the Debian 12 packages that gonio needs to build, test and run, and only those
# that are missing. Says what it does. Needs root (or sudo) only when something is missing.
set -euo pipefail

packages=(
  # toolchain
  build-essential cmake ninja-build pkg-config clang libclang-rt-14-dev
  # libraries the product links
  libmodbus-dev libserialport-dev libceres-dev libeigen3-dev libusb-1.0-0-dev
  # OpenCV's split packages (the libopencv-dev meta package pulls contrib, dnn, highgui...)
  libopencv-core-dev libopencv-imgproc-dev libopencv-imgcodecs-dev libopencv-calib3d-dev
  # GenICam XML and its zipped form
  libpugixml-dev libzip-dev
  # the durable store (SQLite)
  libsqlite3-dev
  # the daemon's HTTP API (server and client)
  libcpp-httplib-dev
  # plumbing
  libtomlplusplus-dev libcli11-dev libspdlog-dev libfmt-dev libexpected-dev nlohmann-json3-dev
  # tests and benchmarks
  libgtest-dev libgmock-dev mbpoll libumockdev-dev umockdev
  # the scipy baseline of the fit benchmark (Debian's python3, /usr/bin/python3)
  python3-scipy python3-numpy
)

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#packages[@]} Debian packages are present"
  exit 0
fi

echo "install-deps: installing ${#missing[@]} missing Debian package(s): ${missing[*]}"
sudo=()
if [ "$(id -u)" -ne 0 ]; then sudo=(sudo); fi
export DEBIAN_FRONTEND=noninteractive
"${sudo[@]}" apt-get update -qq
"${sudo[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}"
echo "install-deps: done"
