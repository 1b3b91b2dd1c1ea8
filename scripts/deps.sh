#!/usr/bin/env bash
# Installs the Debian 12 packages aeroasis builds against, only when some are missing.
# One list, used by the README's commands and by CI.
set -euo pipefail
packages=(
  build-essential cmake ninja-build pkg-config clang-format
  libeigen3-dev libopencv-dev libopencv-contrib-dev libceres-dev
  libgtest-dev libgmock-dev
  chromium  # headless, renders report.html in tests/apps/report_browser_test.cpp
  libcli11-dev libyaml-cpp-dev libspdlog-dev libfmt-dev libgeographiclib-dev
  libexpected-dev nlohmann-json3-dev libexiv2-dev libsqlite3-dev
  zlib1g-dev  # crc32 of the data store's payloads
  libjpeg-dev  # libjpeg directly: its corrupt-data warnings mark a damaged JPEG as corrupt
  libpcl-dev
  liblensfun-dev  # camera crop factors by EXIF make/model: intrinsics of flights without camera.yaml
  libgdal-dev  # GeoTIFF mosaic and DEM of replay (perception/geotiff.hpp)
  libsodium-dev  # Ed25519 signatures of the uplink (uplink/)
  clang libclang-rt-14-dev  # libFuzzer harnesses and their sanitizer runtimes (scripts/fuzz.sh)
  slurm-wlm munge  # campaign --engine slurm; tests/campaign/slurm_cluster_test.sh starts a one-node cluster
)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  echo "aeroasis: installing ${missing[*]}"
  sudo_cmd=()
  [[ $(id -u) -eq 0 ]] || sudo_cmd=(sudo)
  "${sudo_cmd[@]}" apt-get update -qq
  DEBIAN_FRONTEND=noninteractive "${sudo_cmd[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi
