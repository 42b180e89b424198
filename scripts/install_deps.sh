#!/usr/bin/env bash
# Installs what a fresh Debian 12 machine lacks to build and test pnpbench. Idempotent: packages that are
# already installed are skipped, and nothing is done when all are present.
set -euo pipefail

packages=(
  build-essential cmake pkg-config clang-format
  libeigen3-dev libopencv-dev libopengv-dev libceres-dev libtorch-dev
  libcli11-dev libgtest-dev libbenchmark-dev libtomlplusplus-dev
  libopenblas0-openmp python3-matplotlib
  slurm-wlm munge
  clang pybind11-dev python3-dev python3-numpy
  # scripts/fuzz.sh: clang's libFuzzer and sanitizer runtimes (libclang_rt.fuzzer-x86_64.a), its OpenMP,
  # and llvm-symbolizer for the sanitizers' stack traces (clang only recommends them: not installed here).
  libclang-rt-dev libomp-dev llvm
  # scripts/hostile.sh: /usr/bin/time for each case's peak memory.
  time
)

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "install_deps: all ${#packages[@]} packages present"
  exit 0
fi

echo "install_deps: installing ${missing[*]}"
sudo_cmd=""
if [ "$(id -u)" -ne 0 ]; then sudo_cmd="sudo"; fi
export DEBIAN_FRONTEND=noninteractive
$sudo_cmd apt-get update -q
$sudo_cmd apt-get install -y -q --no-install-recommends "${missing[@]}"
