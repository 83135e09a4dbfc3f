#!/usr/bin/env bash
# `cpack` builds the Debian package; its control fields and files are what an `apt-get
# install` needs (docs/deployment.md#the-debian-package): the architecture, Depends from
# dpkg-shlibdeps, the conffile, the units naming /usr, the programs, the data and the jar.
#   deb_contents_test.sh BUILD_DIR WORK_DIR                      the amd64 package
#   deb_contents_test.sh BUILD_DIR WORK_DIR arm64 EMULATOR LIBDIR the arm64 one (the `arm64`
#     preset): its programs run under EMULATOR (qemu-aarch64-static) from the extracted copy,
#     with LIBDIR (the sysroot's LCM) on their library path, as an installed one would run
#     with Debian's liblcm1:arm64
set -euo pipefail
build=$1
work=$2
arch=${3:-amd64}
emulator=()
if [ "$arch" != amd64 ]; then
  emulator=("$4" -E "LD_LIBRARY_PATH=$5")
fi
rm -rf "$work"
mkdir -p "$work"
fail() { echo "FAIL: $*"; exit 1; }
cpack --config "$build/CPackConfig.cmake" -B "$work" > "$work/cpack.log" 2>&1 || { cat "$work/cpack.log"; fail cpack; }
deb=$(sed -n 's/^CPack: - package: \(.*\.deb\) generated\.$/\1/p' "$work/cpack.log")
[ -f "$deb" ] || { cat "$work/cpack.log"; fail "no .deb named in cpack's output"; }
[ "$(dpkg-deb -f "$deb" Package)" = aclm ] || fail "Package"
[ "$(dpkg-deb -f "$deb" Architecture)" = "$arch" ] || fail "Architecture $(dpkg-deb -f "$deb" Architecture)"
depends=$(dpkg-deb -f "$deb" Depends)
for lib in "libc6 (>=" "libstdc++6 (>=" "libmujoco2.2.2" "liblcm1" "libtomlplusplus3" "libsodium23" "iproute2"; do
  grep -qF "$lib" <<< "$depends" || fail "Depends lacks '$lib': $depends"
done
mkdir "$work/control" "$work/root"
dpkg-deb -e "$deb" "$work/control"
[ "$(cat "$work/control/conffiles")" = /etc/aclm/aclm.env ] || fail "conffiles: $(cat "$work/control/conffiles")"
for s in postinst prerm postrm; do [ -x "$work/control/$s" ] || fail "$s missing"; done
grep -q "systemctl enable\|systemctl start" "$work/control/postinst" && fail "postinst enables or starts a unit"
dpkg-deb -x "$deb" "$work/root"
for f in usr/bin/aclm usr/bin/aclm-motor-emulator usr/bin/aclm-sim-scene usr/bin/aclm-lcm-spy \
         usr/share/aclm/config/scenarios/two-robots-flat-box.toml usr/share/aclm/models/b1_z1.xml \
         usr/share/aclm/tools/firmware_run_plot.py usr/share/aclm/tools/blackbox_plot.py \
         usr/share/aclm/tools/robustness_plot.py usr/share/aclm/tools/ablation_plot.py usr/share/aclm/lcm/lcmt_robot_state.lcm \
         usr/share/java/aclm-lcmtypes.jar usr/libexec/aclm/aclm-can-links etc/aclm/aclm.env \
         usr/lib/systemd/system/aclm.service usr/lib/systemd/system/aclm-can.service; do
  [ -e "$work/root/$f" ] || fail "/$f not in the package"
done
grep -qx 'ExecStart=/usr/bin/aclm run --hal can --clock wall --rt $ACLM_ARGS' "$work/root/usr/lib/systemd/system/aclm.service" \
  || fail "aclm.service ExecStart does not name /usr/bin/aclm"
grep -qx "EnvironmentFile=/etc/aclm/aclm.env" "$work/root/usr/lib/systemd/system/aclm.service" || fail "EnvironmentFile"
# Stripped, and the packaged binary starts.
file "$work/root/usr/bin/aclm" | grep -q ", stripped" || fail "aclm not stripped"
if [ "$arch" = arm64 ]; then
  for p in aclm aclm-motor-emulator aclm-sim-scene; do
    file "$work/root/usr/bin/$p" | grep -q "ARM aarch64" || fail "$p is not an aarch64 program: $(file "$work/root/usr/bin/$p")"
  done
fi
"${emulator[@]}" "$work/root/usr/bin/aclm" --help > /dev/null || fail "packaged aclm --help"
if [ "$arch" != amd64 ]; then
  # The bring-up checks from the extracted copy: the configuration comes from its own
  # usr/share/aclm (the search path relative to the binary).
  (cd "$work" && "${emulator[@]}" "$work/root/usr/bin/aclm" doctor --lcm-url memq://) > "$work/doctor.log" 2>&1 \
    || { cat "$work/doctor.log"; fail "packaged aclm doctor"; }
  grep -q " checks, 0 failed" "$work/doctor.log" || { cat "$work/doctor.log"; fail "packaged aclm doctor"; }
  "${emulator[@]}" "$work/root/usr/bin/aclm-motor-emulator" --help > /dev/null || fail "packaged aclm-motor-emulator --help"
  echo "packaged aclm doctor: $(tail -1 "$work/doctor.log")"
fi
echo "PASS: $(basename "$deb"): Depends: $depends"
