#!/usr/bin/env bash
# Installs the Debian packages slamperf builds with, if any is missing (as root; idempotent).
# CUDA is not installed here: the CUDA backend is built when nvcc is already on the machine.
set -euo pipefail

# OpenCV: libopencv-dev holds OpenCVConfig.cmake (the per-module -dev packages have none, so CMake
# would not find OpenCV), libopencv-contrib-dev the rgbd module of bench/opencv_odometry.cpp.
packages=(
  build-essential cmake pkg-config git
  libeigen3-dev libyaml-cpp-dev nlohmann-json3-dev libcli11-dev libfmt-dev
  libopencv-dev libopencv-contrib-dev libpng-dev zlib1g-dev
  libgtest-dev libgmock-dev libbenchmark-dev libglfw3-dev
  ocl-icd-opencl-dev opencl-headers pocl-opencl-icd clinfo
)

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "setup: all ${#packages[@]} Debian packages are installed"
  exit 0
fi
echo "setup: installing ${missing[*]}"
if [ "$(id -u)" -ne 0 ]; then
  echo "setup: needs root to install packages: run it as root or with sudo" >&2
  exit 1
fi
export DEBIAN_FRONTEND=noninteractive
apt-get update -q
apt-get install -y -q --no-install-recommends "${missing[@]}"
