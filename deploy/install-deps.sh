#!/usr/bin/env bash
# Installs every Debian package gyrocal builds, tests or runs with.
# Idempotent: when everything is present it only checks (about 1-2 s).
# Usage: deploy/install-deps.sh   (as root, or with sudo available)
set -euo pipefail

PKGS=(
  build-essential cmake pkg-config git ca-certificates ccache openssl
  libeigen3-dev libceres-dev
  cyclonedds-dev cyclonedds-tools
  libmodbus-dev
  libgrpc++-dev libprotobuf-dev protobuf-compiler protobuf-compiler-grpc
  libsqlite3-dev libssl-dev libpq-dev postgresql
  libspdlog-dev libfmt-dev libcli11-dev nlohmann-json3-dev libcpp-httplib-dev
  libtomlplusplus-dev libboost-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  universal-ctags clang-format
  python3 python3-numpy python3-pymodbus python3-serial-asyncio python3-grpcio
  time   # /usr/bin/time: peak memory in bench/allan_cli.sh (docs/performance.md)
)

missing=()
for p in "${PKGS[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q 'install ok installed'; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#PKGS[@]} packages present"
  exit 0
fi

SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
echo "install-deps: installing ${missing[*]}"
$SUDO apt-get update -qq
DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${PKGS[@]}"
