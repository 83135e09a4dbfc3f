#!/bin/sh
# The safe stop of `aclm run --hal can` (docs/reliability.md): a hung loop under --clock sim
# (the --drill-hang-mpc-at drill) ends in a failed ACLM_DEMAND; the handler that `aclm run`
# installs once the motors are active sends one damping frame to every motor before the
# process aborts. Checked from the outside: aclm dies by SIGABRT after printing the timeout
# and "safe stop: damping sent to every CAN motor", and on every bus the last frame that aclm
# sent to each motor (candump) is a damping frame: kp = 0, kd > 0, torque 0.
# POSIX sh (busybox ash in the VM).  $1 aclm  $2 aclm-motor-emulator  $3 firmware/config
set -u
ACLM=$1
EMU=$2
CONFIG=$3
TMP=$(mktemp -d)
PIDS=""
fail() {
  echo "FAIL: $*"
  for f in "$TMP"/*.log; do echo "--- $f ---"; tail -n 40 "$f"; done
  for p in $PIDS; do kill "$p" 2>/dev/null; done
  rm -rf "$TMP"
  exit 1
}
Q0=0,0.8833,-1.7666,0,0.8833,-1.7666,0,0.8833,-1.7666,0,0.8833,-1.7666,0,2,-1.7,-0.3,0,0,0
BUSES=vcan0,vcan1,vcan2,vcan3,vcan4,vcan5,vcan6
b=0
while [ $b -lt 7 ]; do
  [ -e /sys/class/net/vcan$b ] || { ip link add dev vcan$b type vcan && ip link set up vcan$b; } || fail "vcan$b"
  candump -L vcan$b > "$TMP/dump$b.txt" 2>/dev/null &
  PIDS="$PIDS $!"
  b=$((b + 1))
done
"$EMU" --bus "$BUSES" --robot "$CONFIG/can/b1-z1.toml" --watchdog-ms 60000 --q0 "$Q0" --position-servo \
  > "$TMP/emulator.log" 2>&1 &
EPID=$!
PIDS="$PIDS $EPID"
i=0
until grep -q ready "$TMP/emulator.log" 2>/dev/null; do
  i=$((i + 1)); [ $i -gt 600 ] && fail "emulator never reported ready"
  sleep 0.05
done
sleep 1  # candump has no ready signal

"$ACLM" run --hal can --clock sim --scenario one-robot-flat --config-dir "$CONFIG" --duration 5 \
  --can-interfaces "$BUSES" --lcm-url memq:// --allow-non-rt --drill-hang-mpc-at 0.5 --lockstep-timeout 3 \
  > "$TMP/aclm.log" 2>&1
rc=$?
sleep 1
for p in $PIDS; do kill "$p" 2>/dev/null; done
wait 2>/dev/null
PIDS=""
cat "$TMP/aclm.log"
[ "$rc" -eq 134 ] || fail "aclm exit status $rc, want 134 (SIGABRT after the safe stop)"
echo "ok: aclm aborted (exit 134)"
grep -q "lockstep wait timed out: the stepper waited too long for the MPC solve" "$TMP/aclm.log" || fail "no lockstep timeout message"
echo "ok: the hung MPC solve was named"
grep -q "safe stop: damping sent to every CAN motor" "$TMP/aclm.log" || fail "no safe-stop line"
echo "ok: the safe-stop handler ran"
# Reply ids and the IMU's frames are not commands: the motors' command ids are 1..0x3f here.
motors=0
b=0
while [ $b -lt 7 ]; do
  ids=$(awk '{ split($3, f, "#"); id = f[1]; if (length(f[2]) == 16 && id + 0 < 40 && id != "000") print id }' "$TMP/dump$b.txt" | sort -u)
  for id in $ids; do
    last=$(awk -v id="$id" '{ split($3, f, "#"); if (f[1] == id && length(f[2]) == 16) d = f[2] } END { print d }' "$TMP/dump$b.txt")
    kp=$(echo "$last" | cut -c8-10)
    kd=$(echo "$last" | cut -c11-13)
    [ "$kp" = "000" ] || fail "vcan$b id $id: last frame $last has kp bits $kp (not damping)"
    [ "$kd" != "000" ] || fail "vcan$b id $id: last frame $last has kd = 0"
    motors=$((motors + 1))
  done
  b=$((b + 1))
done
[ "$motors" -eq 20 ] || fail "damping seen for $motors motors, want 20"
echo "ok: the last frame to each of the 20 motors is damping (kp 0, kd > 0)"
rm -rf "$TMP"
echo "PASS"
