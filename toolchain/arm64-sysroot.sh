#!/usr/bin/env bash
# Unpacks Debian's arm64 LCM (liblcm1:arm64, liblcm-dev:arm64) into a sysroot folder that
# toolchain/arm64-linux-gnu.cmake searches: <repository>/build/arm64/sysroot, or
# $ACLM_ARM64_SYSROOT. LCM is the one arm64 library the `arm64` preset needs that is not
# Multi-Arch: same (installing liblcm-dev:arm64 with apt removes the amd64 liblcm-dev,
# liblcm-bin and its lcm-gen), so it is fetched with `apt-get download` (the machine's apt
# sources, no root needed) and unpacked with `dpkg-deb -x`. liblcm1's control files go to
# SYSROOT/DEBIAN, where dpkg-shlibdeps (cpack) reads the library's shlibs and symbols, so the
# arm64 package's Depends on liblcm1 comes from Debian's own metadata.
# Idempotent: when the sysroot holds the candidate versions it only checks (well under a second).
set -euo pipefail

here="$(cd "$(dirname "$0")" && pwd)"
sysroot="$(realpath -m "${ACLM_ARM64_SYSROOT:-$here/../build/arm64/sysroot}")"
packages=(liblcm1:arm64 liblcm-dev:arm64)

want=""
for p in "${packages[@]}"; do
  v="$(apt-cache policy "$p" | sed -n 's/^ *Candidate: //p')"
  if [ -z "$v" ] || [ "$v" = "(none)" ]; then
    echo "arm64-sysroot: apt knows no $p: is arm64 a dpkg architecture (dpkg --add-architecture" \
         "arm64 && apt-get update)?" >&2
    exit 1
  fi
  want+="$p $v"$'\n'
done

stamp="$sysroot/.aclm-sysroot"
if [ -f "$stamp" ] && [ "$(cat "$stamp")" = "${want%$'\n'}" ]; then
  echo "arm64-sysroot: $sysroot holds ${packages[*]} (up to date)"
  exit 0
fi

echo "arm64-sysroot: unpacking ${packages[*]} into $sysroot"
rm -rf "$sysroot"
mkdir -p "$sysroot"
downloads="$(mktemp -d)"
trap 'rm -rf "$downloads"' EXIT
if [ "$(id -u)" -eq 0 ] && id _apt > /dev/null 2>&1; then
  chown _apt "$downloads"  # apt downloads as its _apt user when run as root
fi
(cd "$downloads" && apt-get download -qq "${packages[@]}")
for deb in "$downloads"/*.deb; do
  dpkg-deb -x "$deb" "$sysroot"
  case "$(basename "$deb")" in
    liblcm1_*) dpkg-deb -e "$deb" "$sysroot/DEBIAN" ;;
  esac
done
test -f "$sysroot/usr/include/lcm/lcm-cpp.hpp"
test -e "$sysroot/usr/lib/aarch64-linux-gnu/liblcm.so"
printf '%s' "$want" > "$stamp"
echo "arm64-sysroot: done"
