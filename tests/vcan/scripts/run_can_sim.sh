#!/bin/sh
# One robot over vcan: `aclm run --hal can --clock sim` (the lockstep CAN clock: simulated
# control period, real frames through the kernel) against the aclm-motor-emulator process on
# vcan0..vcan6. Protocol assertions only — the emulator has no physics, so nothing here says
# the robot walks:
#   - the run exits 0, the state machine reaches carry, no robot ever goes to fault;
#   - aclm's CAN counters: every motor replied on every tick (replies = motors x ticks,
#     missing 0), nothing late, duplicate, malformed, unknown or failed to send, no deadline
#     miss, no error frame, no damping entry (no fault-ladder step), one handshake, the IMU
#     answered every request;
#   - the emulator's counters: it received exactly the frames aclm sent (motor frames + IMU
#     requests = aclm's tx), sent exactly the replies aclm counted, saw no unknown id, no wrong
#     length, no set-zero, no watchdog trip, and at the end no motor is in motor mode (the exit
#     frames arrived).
# POSIX sh (busybox ash in the VM). Nothing is timed.
#   $1 aclm   $2 aclm-motor-emulator   $3 firmware/config   $4 simulated seconds
set -u
ACLM=$1
EMU=$2
CONFIG=$3
DURATION=${4:-2}
TMP=$(mktemp -d)
EPID=""
fail() {
  echo "FAIL: $*"
  for f in "$TMP"/*.log; do echo "--- $f ---"; cat "$f"; done
  [ -n "$EPID" ] && kill "$EPID" 2>/dev/null
  rm -rf "$TMP"
  exit 1
}
# key=value from the first line of $1 that contains $2.
value() { grep "$2" "$1" | head -n 1 | tr ' ' '\n' | grep "^$3=" | head -n 1 | cut -d= -f2; }
expect() {  # $1 what $2 got $3 want
  [ "$2" = "$3" ] || fail "$1: got '$2', want '$3'"
  echo "ok: $1 = $3"
}

BUSES=vcan0,vcan1,vcan2,vcan3,vcan4,vcan5,vcan6
# The B1 + Z1 stand keyframe (sim_hal/models/b1_z1.xml), in joint order; the position servo
# stands in for the missing physics (docs/can.md "Emulator").
Q0=0,0.8833,-1.7666,0,0.8833,-1.7666,0,0.8833,-1.7666,0,0.8833,-1.7666,0,2,-1.7,-0.3,0,0,0
# The VM's scheduling gaps exceed the drivers' 25 ms watchdog in wall time.
"$EMU" --bus "$BUSES" --robot "$CONFIG/can/b1-z1.toml" --watchdog-ms 60000 --q0 "$Q0" --position-servo \
  > "$TMP/emulator.log" 2>&1 &
EPID=$!
i=0
until grep -q ready "$TMP/emulator.log" 2>/dev/null; do
  i=$((i + 1)); [ $i -gt 600 ] && fail "emulator never reported ready"
  kill -0 $EPID 2>/dev/null || fail "emulator exited"
  sleep 0.05
done

"$ACLM" run --hal can --clock sim --scenario one-robot-flat --config-dir "$CONFIG" --duration "$DURATION" \
  --can-interfaces "$BUSES" --lcm-url memq:// --allow-non-rt > "$TMP/aclm.log" 2>&1
rc=$?
kill -TERM $EPID
wait $EPID
erc=$?
EPID=""
cat "$TMP/aclm.log"
grep "aclm-motor-emulator" "$TMP/emulator.log"
expect "aclm exit status" "$rc" 0
expect "emulator exit status" "$erc" 0
grep -q "ready -> carry" "$TMP/aclm.log" || fail "the state machine never reached carry"
echo "ok: reached carry"
if grep -q -- "-> fault" "$TMP/aclm.log"; then fail "a robot went to fault"; fi
echo "ok: no fault transition"
grep -q "robot 0: motors deactivated" "$TMP/aclm.log" || fail "no deactivation"

A="$TMP/aclm.log"
K="can robot 0:"
for k in missing late duplicate wrong_length unknown_id bad_frame tx_failures deadline_misses error_frames \
         bus_off damping_entries handshake_timeouts invalid_commands imu_missing; do
  expect "aclm $k" "$(value "$A" "$K" $k)" 0
done
expect "aclm handshakes" "$(value "$A" "$K" handshakes)" 1
motors=$(value "$A" "$K" motors)
ticks=$(value "$A" "$K" ticks)
tx=$(value "$A" "$K" tx)
replies=$(value "$A" "$K" replies)
expect "aclm motors (19 joints, arm_2 on two)" "$motors" 20
# One period per 2 ms of simulated time, plus the handshake and the exit tick.
periods=$(awk "BEGIN { print int($DURATION * 500) }")
[ "$ticks" -ge "$periods" ] || fail "aclm ticks $ticks < $periods periods"
echo "ok: $ticks ticks for $periods periods"
expect "aclm replies (every motor, every tick)" "$replies" $((motors * ticks))
expect "aclm imu samples (every tick)" "$(value "$A" "$K" imu_samples)" "$ticks"

E="$TMP/emulator.log"
S="summary"
expect "emulator motors" "$(value "$E" "$S" motors)" 20
expect "emulator motors left in motor mode" "$(value "$E" "$S" in_motor_mode)" 0
for k in zeros watchdog_trips wrong_length unknown_id; do
  expect "emulator $k" "$(value "$E" "$S" $k)" 0
done
ecmd=$(value "$E" "$S" commands)
eent=$(value "$E" "$S" enters)
eexit=$(value "$E" "$S" exits)
eimu=$(value "$E" "$S" imu_requests)
expect "emulator frames received = aclm frames sent" $((ecmd + eent + eexit + eimu)) "$tx"
erep=$(grep "motor frames" "$E" | sed 's/.*replies \([0-9]*\),.*/\1/')
expect "emulator replies = aclm replies" "$erep" "$replies"
[ "$eexit" -ge 20 ] || fail "exit frames $eexit < 20"
rm -rf "$TMP"
echo "PASS"
