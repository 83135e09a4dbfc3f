#!/usr/bin/env bash
# Installs the Debian 12 packages ACLM needs (as root).
#   install-deps.sh        everything: build, run, every test tier, packaging (the README's
#                          second command and CI)
#   install-deps.sh --run  only what configuring, building and running `aclm` needs (the
#                          README's first command): no Ipopt, cvxopt, cross compiler, qemu,
#                          kernel image or JDK
#   install-deps.sh --arm64  everything, plus the arm64 libraries the `arm64` preset (the whole
#                          `aclm` cross-built for arm64) links: Debian's Multi-Arch: same
#                          `:arm64` packages beside the amd64 ones, and LCM's arm64 packages
#                          unpacked into the build tree's sysroot by toolchain/arm64-sysroot.sh
#                          (liblcm-dev:arm64 is not co-installable: apt would remove the amd64
#                          LCM and its lcm-gen). Adds `dpkg --add-architecture arm64` if missing.
#                          Note: a `:arm64` package must have the same version as its amd64 twin,
#                          so apt upgrades amd64 libc6 & co. to the archive's current versions
#                          when the machine lags behind the security updates.
# Idempotent: when everything is present it only checks and returns (about a second).
set -euo pipefail

mode=all
case "${1:-}" in
  "") ;;
  --run) mode=run ;;
  --arm64) mode=arm64 ;;
  *) echo "usage: install-deps.sh [--run | --arm64]" >&2; exit 2 ;;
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
# The arm64 libraries of the `arm64` preset (docs/deployment.md#arm64). Header-only
# dependencies (Eigen, CLI11, nlohmann-json) are architecture independent and come from above;
# lcm-gen stays the amd64 one; LCM's arm64 library and headers go into the sysroot.
arm64_packages=(
  libmujoco-dev:arm64 libsodium-dev:arm64 libtomlplusplus-dev:arm64
  libosmesa6-dev:arm64 zlib1g-dev:arm64
  libglib2.0-0:arm64  # liblcm1's own dependency (the sysroot's liblcm.so.1 links it)
  libgtest-dev:arm64 libgmock-dev:arm64 libbenchmark-dev:arm64
)
packages=("${run_packages[@]}")
if [ "$mode" != run ]; then
  packages+=("${test_packages[@]}")
fi
if [ "$mode" = arm64 ]; then
  if ! dpkg --print-foreign-architectures | grep -qx arm64; then
    if [ "$(id -u)" -ne 0 ]; then
      echo "install-deps: arm64 is not a dpkg architecture here: run this script as root" >&2
      exit 1
    fi
    echo "install-deps: dpkg --add-architecture arm64"
    dpkg --add-architecture arm64
    apt-get update -qq
  fi
  packages+=("${arm64_packages[@]}")
fi

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

# LCM for arm64 into <repository>/build/arm64/sysroot (no root needed; after the packages,
# which bring apt-get and dpkg-deb).
arm64_sysroot() {
  if [ "$mode" = arm64 ]; then
    "$(dirname "$0")/arm64-sysroot.sh"
  fi
}

if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#packages[@]} packages present ($mode)"
  arm64_sysroot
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
arm64_sysroot
echo "install-deps: done"
