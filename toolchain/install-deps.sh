#!/usr/bin/env bash
# Installs the Debian 12 packages ACLM needs (as root).
#   install-deps.sh        everything: build, run, every test tier, packaging (the README's
#                          second command and CI)
#   install-deps.sh --run  only what configuring, building and running `aclm` needs (the
#                          README's first command): no Ipopt, cvxopt, cross compiler, qemu,
#                          kernel image or JDK
# Idempotent: when everything is present it only checks and returns (about a second).
set -euo pipefail

mode=all
case "${1:-}" in
  "") ;;
  --run) mode=run ;;
  *) echo "usage: install-deps.sh [--run]" >&2; exit 2 ;;
esac

run_packages=(
  # build
  build-essential cmake ninja-build pkg-config git
  # libraries
  libeigen3-dev liblcm-dev liblcm-bin libglib2.0-dev libmujoco-dev
  libqhull-dev  # mujoco::mujoco lists /usr/include/libqhull_r in its interface includes
  libcli11-dev libtomlplusplus-dev nlohmann-json3-dev libosmesa6-dev
  libsodium-dev  # crypto_auth of operator commands (docs/reliability.md)
  # the main job's plot
  python3 python3-matplotlib
  # found when the release tree is configured (the `run` preset shares it; small)
  libgtest-dev libgmock-dev googletest libbenchmark-dev
)
test_packages=(
  # tests and benchmarks
  coinor-libipopt-dev python3-cvxopt
  clang  # libFuzzer for tests/fuzz (clang 14 in Debian 12)
  # aarch64 cross build and its emulator
  g++-aarch64-linux-gnu qemu-user-static
  # real SocketCAN under qemu: Debian's kernel (has can, can-raw, can-dev, vcan), busybox, peers
  qemu-system-x86 linux-image-amd64 busybox-static can-utils cpio gzip kmod
  # packaging (cpack's dpkg-shlibdeps reads ELF files with `file`), the service's tools, and
  # the Java LCM types for lcm-spy (aclm-lcmtypes.jar) and the log-decoding test
  file dpkg-dev iproute2 util-linux default-jdk-headless liblcm-java
)
packages=("${run_packages[@]}")
if [ "$mode" = all ]; then
  packages+=("${test_packages[@]}")
fi

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#packages[@]} packages present ($mode)"
  exit 0
fi

if [ "$(id -u)" -ne 0 ]; then
  echo "install-deps: missing packages: ${missing[*]}" >&2
  echo "install-deps: run this script as root (or install them with apt-get)" >&2
  exit 1
fi

echo "install-deps: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
apt-get update -qq
apt-get install -y -qq --no-install-recommends "${missing[@]}"
echo "install-deps: done"
