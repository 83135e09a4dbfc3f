#!/usr/bin/env bash
# `cmake --install` into a fresh prefix, then the installed programs run from the installed
# files alone (docs/deployment.md): the layout, the units naming the installed paths, a short
# `aclm run --hal sim` writing its CSV, render and plot from share/aclm, aclm-sim-scene, and
# the site's directory (<prefix>/etc/aclm) overriding the shipped configuration and model.
#   install_tree_test.sh BUILD_DIR WORK_DIR
set -euo pipefail
build=$1
work=$2
rm -rf "$work"
mkdir -p "$work"
prefix=$work/usr
fail() { echo "FAIL: $*"; exit 1; }

cmake --install "$build" --prefix "$prefix" > "$work/install.log" || fail "cmake --install (see $work/install.log)"

for f in bin/aclm bin/aclm-motor-emulator bin/aclm-sim-scene \
         share/aclm/config/scenarios/two-robots-flat-box.toml share/aclm/config/robots/b1-z1.toml \
         share/aclm/config/can/b1-z1.toml share/aclm/models/b1_z1.xml \
         share/aclm/tools/firmware_run_plot.py share/aclm/tools/blackbox_plot.py share/aclm/tools/robustness_plot.py \
         share/aclm/tools/ablation_plot.py share/aclm/lcm/lcmt_robot_state.lcm \
         lib/systemd/system/aclm.service lib/systemd/system/aclm-can.service \
         libexec/aclm/aclm-can-links etc/aclm/aclm.env; do
  [ -e "$prefix/$f" ] || fail "$prefix/$f not installed"
done
[ -x "$prefix/libexec/aclm/aclm-can-links" ] || fail "aclm-can-links not executable"
unit=$prefix/lib/systemd/system/aclm.service
grep -qx "ExecStart=$prefix/bin/aclm run --hal can --clock wall --rt \$ACLM_ARGS" "$unit" || fail "ExecStart in $unit"
grep -qx "EnvironmentFile=$prefix/etc/aclm/aclm.env" "$unit" || fail "EnvironmentFile in $unit"
grep -qx "Restart=no" "$unit" || fail "Restart=no in $unit"
grep -qx "ExecStart=$prefix/libexec/aclm/aclm-can-links up" "$prefix/lib/systemd/system/aclm-can.service" \
  || fail "aclm-can.service ExecStart"

# Run from a directory outside the source and build trees, with no source tree named.
run_dir=$work/run
mkdir -p "$run_dir"
cd "$run_dir"
unset ACLM_SOURCE_DIR
"$prefix/bin/aclm" run --hal sim --duration 2 --no-telemetry > run.log 2>&1 || { cat run.log; fail "installed aclm run"; }
grep -q "aclm: summary after 2.00 s" run.log || { cat run.log; fail "no summary in the run's output"; }
for f in aclm-run.csv aclm-run.png aclm-run-plot.png; do
  [ -s "$f" ] || { cat run.log; fail "the installed run wrote no $f"; }
done
[ "$(wc -l < aclm-run.csv)" -gt 100 ] || fail "aclm-run.csv has fewer than 100 rows"

"$prefix/bin/aclm-sim-scene" --scene two-robots-flat-box --xml scene.xml > scene.log 2>&1 || { cat scene.log; fail "installed aclm-sim-scene"; }
grep -q "<mujoco" scene.xml || fail "aclm-sim-scene wrote no MJCF"

# The site's directory: a scenario only the site has is found, and a site copy of a shipped
# file overrides it (a broken robot file makes the default scenario fail, naming the site path).
site=$prefix/etc/aclm
mkdir -p "$site/scenarios" "$site/robots" "$site/models"
cp "$prefix/share/aclm/config/scenarios/two-robots-flat-box.toml" "$site/scenarios/site-only.toml"
"$prefix/bin/aclm" doctor --scenario site-only --lcm-url memq:// > doctor_site.log 2>&1 || true
grep -q "PASS config: scenario 'site-only'" doctor_site.log || { cat doctor_site.log; fail "site-only scenario not found"; }
sed 's/^mass *=.*/mass = -1.0/' "$prefix/share/aclm/config/robots/b1-z1.toml" > "$site/robots/b1-z1.toml"
grep -q "^mass = -1.0" "$site/robots/b1-z1.toml" || fail "test set-up: no mass key in robots/b1-z1.toml"
"$prefix/bin/aclm" doctor --lcm-url memq:// > doctor_override.log 2>&1 && fail "doctor passed with a broken site robot file"
grep -q "FAIL config: .*$site/robots/b1-z1.toml" doctor_override.log || { cat doctor_override.log; fail "site robot file did not override"; }
rm "$site/robots/b1-z1.toml"
# The emulator finds a CAN config by name on the same path (here the site's; it then stops at
# the bus count, before opening any socket).
mkdir -p "$site/can"
cp "$prefix/share/aclm/config/can/b1-z1.toml" "$site/can/site-can.toml"
"$prefix/bin/aclm-motor-emulator" --robot site-can --bus vcan0 > emulator.log 2>&1 && fail "emulator accepted one bus"
grep -q "the bus map has 7 buses" emulator.log || { cat emulator.log; fail "emulator did not find the site CAN config"; }
# The model: a broken site copy is the one loaded (and refused, naming it).
echo "<mujoco><broken" > "$site/models/b1_z1.xml"
"$prefix/bin/aclm" run --hal sim --duration 0.1 --no-outputs --no-telemetry > run_model.log 2>&1 && fail "run passed with a broken site model"
grep -q "$site/models/b1_z1.xml" run_model.log || { cat run_model.log; fail "site model did not override"; }
echo "PASS: installed tree at $prefix runs from its own files; site overrides work"
