#!/usr/bin/env bash
# Installs rftdem's build and run dependencies from Debian 12's packages.
# Skips apt entirely when every package is already installed, so re-running is cheap.
set -euo pipefail

PACKAGES=(
  build-essential cmake pkg-config git clang-format
  libeigen3-dev libopenblas-dev zlib1g-dev
  libtrilinos-anasazi-dev libtrilinos-teuchos-dev libtrilinos-epetra-dev
  libtrilinos-kokkos-dev libtrilinos-kokkos-kernels-dev libtrilinos-belos-dev
  libtrilinos-aztecoo-dev libtrilinos-xpetra-dev libtrilinos-thyra-dev
  libtrilinos-epetraext-dev libtrilinos-triutils-dev libtrilinos-rtop-dev libtrilinos-tpetra-dev
  libopenmpi-dev openmpi-bin
  libhdf5-openmpi-dev hdf5-tools
  libnlopt-cxx-dev
  catch2 libtomlplusplus-dev libcli11-dev libfmt-dev libspdlog-dev
  python3 python3-matplotlib python3-h5py python3-numpy
  python3-vtk9  # VTK's own reader checks the VTK output (tests/app/check_vtk.py)
  pybind11-dev python3-dev python3-pytest python3-openturns python3-pandas  # the Python module (python/), its tests and the OpenTURNS example
)

missing=()
for p in "${PACKAGES[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "setup: all ${#PACKAGES[@]} packages present, skipping apt"
  exit 0
fi

echo "setup: installing ${#missing[@]} missing packages: ${missing[*]}"
SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
echo "setup: done"
