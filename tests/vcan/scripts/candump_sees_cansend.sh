#!/bin/sh
# The kernel's CAN works: frames sent with cansend (can-utils) are seen by candump -L on
# the same vcan interface, in order, and candump's own id filter applies. POSIX sh (busybox
# ash in the VM). No timing: we wait until candump's socket is registered with the kernel
# (/proc/net/can/rcvlist_*) before sending, and candump -n exits after N frames.
set -u
IFACE=${1:-vcan0}
LOG=$(mktemp)
fail() { echo "FAIL: $*"; echo "--- candump log ---"; cat "$LOG"; rm -f "$LOG"; exit 1; }

# Receivers registered on $IFACE, over every kernel receive list (all, fil, inv, sff, eff, err).
receivers() { cat /proc/net/can/rcvlist_* 2>/dev/null | grep -c "^ *$IFACE "; }

# Run candump in the background until it has exactly N frames; $1: N, rest: filter spec.
start_candump() {
  n=$1; shift
  before=$(receivers)
  candump -L -n "$n" "$@" > "$LOG" 2>&1 &
  DUMP=$!
  i=0
  while [ "$(receivers)" -le "$before" ]; do
    i=$((i + 1))
    [ $i -gt 600 ] && fail "candump never registered a receiver on $IFACE"
    kill -0 $DUMP 2>/dev/null || fail "candump exited early"
    sleep 0.05
  done
}

wait_candump() {
  i=0
  while kill -0 $DUMP 2>/dev/null; do
    i=$((i + 1))
    [ $i -gt 600 ] && { kill $DUMP; fail "candump did not see all frames"; }
    sleep 0.05
  done
  wait $DUMP || fail "candump failed"
}

[ -r /proc/net/can/rcvlist_all ] || fail "no /proc/net/can/rcvlist_all: is the can module loaded?"

# 1. Standard, extended and remote frames, in order.
start_candump 3 "$IFACE"
cansend "$IFACE" 123#DEADBEEF || fail "cansend 123#DEADBEEF"
cansend "$IFACE" 1ABCDEF0#0102030405060708 || fail "cansend extended"
cansend "$IFACE" 7FF#R || fail "cansend remote"
wait_candump
# candump -L lines: "(seconds.micros) iface id#data"
got=$(sed 's/^([0-9]*\.[0-9]*) //' "$LOG")
want="$IFACE 123#DEADBEEF
$IFACE 1ABCDEF0#0102030405060708
$IFACE 7FF#R"
[ "$got" = "$want" ] || fail "candump saw
$got
expected
$want"
grep -q '^([0-9][0-9]*\.[0-9]\{6\}) ' "$LOG" || fail "candump -L line without a timestamp"

# 2. candump's filter (id:mask) is applied by the kernel: only 0x123 gets through.
start_candump 1 "$IFACE,123:7FF"
cansend "$IFACE" 124#00 || fail "cansend 124#00"
cansend "$IFACE" 123#CAFE || fail "cansend 123#CAFE"
wait_candump
got=$(sed 's/^([0-9]*\.[0-9]*) //' "$LOG")
[ "$got" = "$IFACE 123#CAFE" ] || fail "filtered candump saw '$got', expected '$IFACE 123#CAFE'"

rm -f "$LOG"
echo "PASS: candump -L saw exactly what cansend sent on $IFACE"
