#!/bin/sh
# A rung of the CAN fault ladder in a whole `aclm run --hal can --clock sim`, and the operator's
# signed reset over LCM that clears it (docs/reliability.md "Operator stop, reset and
# re-arming"; docs/can.md "The fault ladder"):
#   - the emulator's bus 2 goes silent after a fixed number of received frames (so at the same
#     point of the run however slowly the VM runs) for 100 ticks, then answers again;
#   - aclm's robot 0 goes to fault with the rung named in the transition ("CAN fault ladder:
#     robot 0 rung missing: motor ... consecutive ticks without a reply");
#   - `aclm command reset` without a readable key sends nothing; with the team's key (named in
#     the scenario's [commands] key_file; real UDP multicast on lo) it is acked as accepted;
#   - the robot leaves fault for damping (operator reset), its backend re-activated (a second
#     handshake in aclm's CAN counters), and it does not re-arm by itself (no --auto-rearm); the
#     operator's SIGINT then ends the run through the stop sequence with exit 0.
# The emulator runs with 0.5 N·m of stiction per joint: the MIT codec's τ = 0 is half an LSB
# off, and without stiction that bias creeps the damped joints (no gravity, no ground) by
# radians during the seconds of wall time the VM takes, past their ranges, and the safety
# machine then rightly refuses the reset (joint limit).
# POSIX sh (busybox ash in the VM).  $1 aclm  $2 aclm-motor-emulator  $3 firmware/config
set -u
ACLM=$1
EMU=$2
CONFIG=$3
TMP=$(mktemp -d)
PIDS=""
fail() {
  echo "FAIL: $*"
  for f in "$TMP"/*.log; do echo "--- $f ---"; tail -n 60 "$f"; done
  for p in $PIDS; do kill "$p" 2>/dev/null; done
  rm -rf "$TMP"
  exit 1
}
Q0=0,0.8833,-1.7666,0,0.8833,-1.7666,0,0.8833,-1.7666,0,0.8833,-1.7666,0,2,-1.7,-0.3,0,0,0
BUSES=vcan0,vcan1,vcan2,vcan3,vcan4,vcan5,vcan6
b=0
while [ $b -lt 7 ]; do
  [ -e /sys/class/net/vcan$b ] || { ip link add dev vcan$b type vcan && ip link set up vcan$b; } || fail "vcan$b"
  b=$((b + 1))
done
# LCM's UDP multicast on the loopback device (the VM has no other network).
ip link set dev lo multicast on 2>/dev/null
ip route add 224.0.0.0/4 dev lo 2>/dev/null
URL="udpm://239.255.76.73:7673?ttl=0"

# The team's key, named in a copy of the one-robot scenario.
"$ACLM" command keygen "$TMP/team.key" > "$TMP/keygen.log" 2>&1 || fail "aclm command keygen"
SCENARIO=$TMP/one-robot-can-reset.toml
cp "$CONFIG/scenarios/one-robot-flat.toml" "$SCENARIO" || fail "copy scenario"
printf '\n[commands]\nkey_file = "%s"\n' "$TMP/team.key" >> "$SCENARIO"

# One tick sends 20 motor frames and one IMU request: 21 frames. The handshake and stand-up
# are over by t = 2 s (1000 ticks); silence from about t = 2.4 s for 100 ticks.
"$EMU" --bus "$BUSES" --robot "$CONFIG/can/b1-z1.toml" --watchdog-ms 60000 --q0 "$Q0" --position-servo --stiction 0.5 \
  --silent-bus 2 --silent-after-frames 25000 --silent-for-frames 2100 > "$TMP/emulator.log" 2>&1 &
EPID=$!
PIDS="$PIDS $EPID"
i=0
until grep -q ready "$TMP/emulator.log" 2>/dev/null; do
  i=$((i + 1)); [ $i -gt 600 ] && fail "emulator never reported ready"
  sleep 0.05
done

# The run is long (60 s of simulated time) and ends by SIGINT once the reset has taken effect:
# a short run (it was 6 s) could end before the reset reached it on a slow VM.
"$ACLM" run --hal can --clock sim --config "$SCENARIO" --config-dir "$CONFIG" --duration 60 \
  --can-interfaces "$BUSES" --lcm-url "$URL" --allow-non-rt > "$TMP/aclm.log" 2>&1 &
APID=$!
PIDS="$PIDS $APID"
i=0
until grep -q -- "-> fault" "$TMP/aclm.log" 2>/dev/null; do
  kill -0 "$APID" 2>/dev/null || fail "aclm ended before robot 0 went to fault"
  i=$((i + 1)); [ $i -gt 6000 ] && fail "no fault transition within 300 s"
  sleep 0.05
done
grep -- "-> fault" "$TMP/aclm.log" | head -n 1
grep -q -- "-> fault (CAN fault ladder: robot 0 rung missing: motor .* consecutive ticks without a reply" "$TMP/aclm.log" ||
  fail "the fault transition does not name the fault ladder's rung"
echo "ok: robot 0 went to fault, the transition names the rung"

# Without the key the operator's tool sends nothing (the controller refuses unsigned resets
# with --hal can: tests/firmware/command_auth_test.cc).
"$ACLM" command reset --config "$SCENARIO" --config-dir "$CONFIG" --lcm-url "$URL" --key /nonexistent.key \
  --wait 5 > "$TMP/reset_nokey.log" 2>&1 && fail "a reset without a readable key was sent"
echo "ok: no reset is sent without the key"
"$ACLM" command reset --config "$SCENARIO" --config-dir "$CONFIG" --lcm-url "$URL" --seq-file "$TMP/op.seq" \
  --wait 20 > "$TMP/reset.log" 2>&1 || fail "aclm command reset: exit $?"
cat "$TMP/reset.log"
grep -q "accepted" "$TMP/reset.log" || fail "the reset was not acked as accepted"
echo "ok: the signed reset was acked as accepted"

i=0
until grep -q "robot 0: fault -> damping (operator reset)" "$TMP/aclm.log" 2>/dev/null; do
  kill -0 "$APID" 2>/dev/null || break
  i=$((i + 1)); [ $i -gt 2400 ] && fail "the reset took no effect within 120 s"
  sleep 0.05
done
# At least a second of run time in damping (two progress lines after the reset: the no-re-arm
# check below), then the operator's Ctrl-C.
i=0
until [ "$(sed -n '/robot 0: fault -> damping (operator reset)/,$p' "$TMP/aclm.log" | grep -c '^  t = ')" -ge 2 ]; do
  kill -0 "$APID" 2>/dev/null || break
  i=$((i + 1)); [ $i -gt 2400 ] && fail "no run time passed in damping within 120 s"
  sleep 0.05
done
kill -INT "$APID" 2>/dev/null
wait "$APID"
rc=$?
PIDS="$EPID"
kill -TERM "$EPID" 2>/dev/null
wait "$EPID" 2>/dev/null
PIDS=""
cat "$TMP/aclm.log"
[ "$rc" -eq 0 ] || fail "aclm exit status $rc, want 0 (robot 0 left fault)"
echo "ok: aclm exited 0"
grep -q "robot 0: fault -> damping (operator reset)" "$TMP/aclm.log" || fail "no fault -> damping (operator reset) transition"
echo "ok: robot 0 left fault for damping by the operator's reset"
sed -n '/robot 0: fault -> damping (operator reset)/,$p' "$TMP/aclm.log" | grep -q "robot 0: damping -> stand-up" &&
  fail "robot 0 re-armed by itself after the reset (no --auto-rearm)"
echo "ok: no automatic re-arming after the reset"
# The backend's second handshake: ResetFault (exit frames) and Activate after the reset.
hs=$(grep "can robot 0:" "$TMP/aclm.log" | tail -n 1 | tr ' ' '\n' | grep '^handshakes=' | cut -d= -f2)
[ "${hs:-0}" = 2 ] || fail "aclm's CAN backend completed ${hs:-0} handshakes, want 2 (start + after the reset)"
echo "ok: the backend was re-activated after the reset (handshakes = 2)"
rm -rf "$TMP"
echo "PASS"
