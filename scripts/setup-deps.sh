#!/usr/bin/env bash
# Installs from Debian everything adfield's build, tests and figures need.
# Idempotent: returns in well under a second when all packages are present.
# usage: setup-deps.sh [--bench] [--format] [--slurm]
# Reports which BLAS implementation libtorch will load through libblas.so.3.
set -euo pipefail

PACKAGES=(
  build-essential cmake pkg-config
  libeigen3-dev libcli11-dev libtomlplusplus-dev libhdf5-dev hdf5-tools libspdlog-dev catch2
  libtorch-dev libopenblas0-pthread libopenblas-pthread-dev
  libdnnl-dev  # oneDNN's headers: dqn-train's GEMMs (the library itself comes with libtorch)
  python3 python3-h5py python3-matplotlib python3-numpy python3-torch
)

# --bench: also what the benchmarks compare with (PCL for bench/icp), not needed to build or test.
# --format: clang-format, for make format and make format-check (CI).
# --slurm: a single-node Slurm with accounting, for make test-slurm (tests/slurm/cluster.sh).
for arg in "$@"; do
  case "$arg" in
    --bench) PACKAGES+=(libpcl-dev) ;;
    --format) PACKAGES+=(clang-format) ;;
    --slurm) PACKAGES+=(slurmctld slurmd slurm-client munge slurmdbd mariadb-server) ;;
    *) echo "setup-deps: unknown option '$arg' (--bench, --format, --slurm)" >&2; exit 2 ;;
  esac
done

missing=()
for p in "${PACKAGES[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -gt 0 ]; then
  echo "setup-deps: installing ${missing[*]}" >&2
  SUDO=""
  [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  export DEBIAN_FRONTEND=noninteractive
  $SUDO apt-get update -qq
  $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >&2
fi

# libtorch links the generic libblas.so.3; the alternatives system decides which
# implementation that is. The reference BLAS is several times slower, so prefer OpenBLAS.
arch_dir="/usr/lib/$(dpkg-architecture -qDEB_HOST_MULTIARCH 2>/dev/null || echo x86_64-linux-gnu)"
blas_link="$arch_dir/libblas.so.3"
openblas_blas=$(ls "$arch_dir"/openblas-pthread/libblas.so.3 2>/dev/null || true)
if [ -n "$openblas_blas" ]; then
  current=$(readlink -f "$blas_link" 2>/dev/null || true)
  if [ "$current" != "$(readlink -f "$openblas_blas")" ]; then
    SUDO=""
    [ "$(id -u)" -ne 0 ] && SUDO="sudo"
    $SUDO update-alternatives --set "libblas.so.3-$(basename "$arch_dir")" "$openblas_blas" >&2 || true
  fi
fi
echo "setup-deps: libblas.so.3 -> $(readlink -f "$blas_link" 2>/dev/null || echo 'not found')" >&2
