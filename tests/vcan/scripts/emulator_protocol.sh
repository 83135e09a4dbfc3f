#!/bin/sh
# aclm-motor-emulator (the binary) answers like MIT-Cheetah drivers and the project's CAN
# IMU, checked with can-utils only (cansend in, candump -L out): no project code on this
# side of the wire. POSIX sh (busybox ash in the VM).
#   $1: the aclm-motor-emulator binary   $2: its CAN config (firmware/config/can/b1-z1.toml)
# Protocol facts checked (docs/can.md): an enter-motor-mode frame to a motor's id is
# answered on the bus's reply id 0x000 with 6 bytes whose first is the motor id; a frame to
# an id no motor has gets no reply; a motor at rest reports q = 0, dq = 0, tau = 0, i.e.
# 0x7FFF / 0x7FF / 0x7FF with the floor(... + 1e-6) rule; the IMU answers a request on 0x050
# with three frames 0x051, 0x052, 0x053. Ordering, not timing: the emulator handles its
# socket's frames in order, so replies 01, 02, 03 with nothing between prove 04 got none.
set -u
EMU=$1
CFG=$2
TMP=$(mktemp -d)
EPID=""
fail() {
  echo "FAIL: $*"
  for f in "$TMP"/*.log; do echo "--- $f ---"; cat "$f"; done
  [ -n "$EPID" ] && kill "$EPID" 2>/dev/null
  rm -rf "$TMP"
  exit 1
}
receivers() { cat /proc/net/can/rcvlist_* 2>/dev/null | grep -c "^ *$1 "; }
wait_receivers() {  # $1 iface, $2 count to exceed
  i=0
  while [ "$(receivers "$1")" -le "$2" ]; do
    i=$((i + 1)); [ $i -gt 600 ] && fail "no new receiver on $1"; sleep 0.05
  done
}
wait_exit() {  # $1 pid, $2 what
  i=0
  while kill -0 "$1" 2>/dev/null; do
    i=$((i + 1)); [ $i -gt 600 ] && { kill "$1"; fail "$2"; }; sleep 0.05
  done
  wait "$1" || fail "$2 (exit status)"
}
frames() { sed 's/^([0-9]*\.[0-9]*) //' "$1"; }

BUSES=vcan0,vcan1,vcan2,vcan3,vcan4,vcan5,vcan6
"$EMU" --bus "$BUSES" --robot "$CFG" --watchdog-ms 60000 > "$TMP/emulator.log" 2>&1 &
EPID=$!
i=0
until grep -q ready "$TMP/emulator.log"; do
  i=$((i + 1)); [ $i -gt 600 ] && fail "emulator never reported ready"
  kill -0 $EPID 2>/dev/null || fail "emulator exited"
  sleep 0.05
done

# 1. Replies on vcan0 (LF leg: motors 1, 2, 3).
before=$(receivers vcan0)
candump -L -n 3 vcan0,000:7FF > "$TMP/replies.log" 2>&1 &
DUMP=$!
wait_receivers vcan0 "$before"
for id in 001 004 002 003; do
  cansend vcan0 "$id#FFFFFFFFFFFFFFFC" || fail "cansend $id"
done
wait_exit $DUMP "candump did not see three replies"
got=$(frames "$TMP/replies.log")
want="vcan0 000#017FFF7FF7FF
vcan0 000#027FFF7FF7FF
vcan0 000#037FFF7FF7FF"
[ "$got" = "$want" ] || fail "replies on vcan0:
$got
expected
$want"

# 2. The IMU on vcan6: one request, three frames.
before=$(receivers vcan6)
candump -L -n 3 vcan6,051:7FF,052:7FF,053:7FF > "$TMP/imu.log" 2>&1 &
DUMP=$!
wait_receivers vcan6 "$before"
cansend vcan6 050#07 || fail "cansend IMU request"
wait_exit $DUMP "candump did not see three IMU frames"
ids=$(frames "$TMP/imu.log" | sed 's/^vcan6 \([0-9A-F]*\)#.*/\1/' | tr '\n' ' ')
[ "$ids" = "051 052 053 " ] || fail "IMU frames: '$ids', expected '051 052 053 '"

kill $EPID
wait $EPID 2>/dev/null
EPID=""
rm -rf "$TMP"
echo "PASS: aclm-motor-emulator answers enter-motor-mode and IMU requests as specified"
