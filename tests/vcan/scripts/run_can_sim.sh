#!/bin/sh
# `aclm run --hal can --clock sim` (the lockstep CAN clock: simulated control period, real
# frames through the kernel) against one aclm-motor-emulator process per robot: robot 0 on
# vcan0..vcan6, robot 1 (with $5 = 2) on vcan7..vcan13 (created here: the harness brings up
# vcan0..vcan7). Every robot's buses are checked. Protocol assertions only — the emulator has no physics, so nothing here says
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
# With $6 = launch the same team runs as `aclm launch --hal can --clock sim`: the simulator's
# part is the CAN lockstep's clock, the coordinator plans, and each robot's own process
# (aclm run --robot I) drives only its own buses; the same assertions hold per robot, plus
# every part's exit and the clock part's summary.
#   $1 aclm   $2 aclm-motor-emulator   $3 firmware/config   $4 simulated seconds   $5 robots (1, 2)
# With $6 = killed the launched team's robot 1 process is SIGKILLed once both robots carry
# (its computer dies): the CAN stepper counts robot 1 itself from then on, the team holds
# (robot 0 carry -> ready, never a fault), the run reaches its duration, the launcher names
# the part and exits non-zero; robot 0's buses keep every assertion (its emulator's too), and
# robot 1's emulator still answers (its watchdog, 60 s here, is the drivers' own reaction).
#   $6 run (one process, the default) | launch (one process per part) | killed (launch, robot 1
#      killed)
# With $6 = wall the launched team runs on the wall clock (`aclm launch --hal can --clock wall
# --rt`): no lockstep, each robot's part on its own 500 Hz timer against its emulator in real
# time, the coordinator's part stepping the supervisor on its own clock from the robots' common
# start (unix buses only: the qemu tier's TCG is about 100 times slower than real time). The
# emulators run SCHED_FIFO 90 where allowed: they stand in for the drivers' own
# microcontrollers, which the host's load never delays. Real time on a shared host misses some
# replies: the reply, tick and IMU counts are printed, not asserted; every other check holds
# (the frames the emulator received are exactly those aclm sent, no fault-ladder step, no fault,
# every part exits 0, the exit frames arrived). With $6 = wall-mirror the same with
# --mirror-ports: no part maps shared memory (checked in /proc while the team carries) and no
# simulator's part is started; the robots' first readings, the go, their starts, the team's
# start in team time and the run's end cross as mirrored ports, as between computers; a late
# robot 0 process is refused by the formed team. With $6 = wall-drift the same with every
# robot's clock gaining 400 µs/s (--clock-drift-ppm): the coordinator's probes see it, each
# robot's run time is slewed to follow it, and less than 0.5 ms of the gain is left.
#   $7 vcan (the default: vcan interfaces, the qemu tier) | unix (unix buses, hal/can/transport.h:
#      the same frames over AF_UNIX seqpacket sockets, natively on a host without AF_CAN; the
#      bus names carry this script's pid, so two runs never share one)
set -u
ACLM=$1
EMU=$2
CONFIG=$3
DURATION=${4:-2}
ROBOTS=${5:-1}
MODE=${6:-run}
TRANSPORT=${7:-vcan}
WALL=0
MIRROR=0
case $MODE in wall) WALL=1 ;; wall-mirror|wall-drift) WALL=1; MIRROR=1 ;; esac
case $TRANSPORT in vcan|unix) ;; *) echo "FAIL: transport must be vcan or unix, got $TRANSPORT"; exit 1 ;; esac
TOKEN=$(($$ % 10000))
TMP=$(mktemp -d)
EPIDS=""
fail() {
  echo "FAIL: $*"
  for f in "$TMP"/*.log; do echo "--- $f ---"; cat "$f"; done
  for p in $EPIDS; do kill "$p" 2>/dev/null; done
  rm -rf "$TMP"
  exit 1
}
# key=value from the first line of $1 that contains $2.
value() { grep "$2" "$1" | head -n 1 | tr ' ' '\n' | grep "^$3=" | head -n 1 | cut -d= -f2; }
expect() {  # $1 what $2 got $3 want
  [ "$2" = "$3" ] || fail "$1: got '$2', want '$3'"
  echo "ok: $1 = $3"
}

case $ROBOTS in
  1) SCENARIO=one-robot-flat ;;
  2) SCENARIO=two-robots-flat-box ;;
  *) fail "robots must be 1 or 2, got $ROBOTS" ;;
esac
# The B1 + Z1 stand keyframe (sim_hal/models/b1_z1.xml), in joint order; the position servo
# stands in for the missing physics (docs/can.md "Emulator").
Q0=0,0.8833,-1.7666,0,0.8833,-1.7666,0,0.8833,-1.7666,0,0.8833,-1.7666,0,2,-1.7,-0.3,0,0,0
ALL=""
r=0
while [ $r -lt "$ROBOTS" ]; do
  BUSES=""
  b=0
  while [ $b -lt 7 ]; do
    n=$((r * 7 + b))
    if [ "$TRANSPORT" = unix ]; then
      BUSES="$BUSES${BUSES:+,}unix:${TOKEN}r${r}b${b}"
    else
      if [ ! -e /sys/class/net/vcan$n ]; then
        ip link add dev vcan$n type vcan && ip link set up vcan$n || fail "cannot create vcan$n"
      fi
      BUSES="$BUSES${BUSES:+,}vcan$n"
    fi
    b=$((b + 1))
  done
  ALL="$ALL${ALL:+,}$BUSES"
  # The VM's scheduling gaps exceed the drivers' 25 ms watchdog in wall time.
  PRIO=""
  if [ $WALL = 1 ] && chrt -f 90 true 2>/dev/null; then PRIO="chrt -f 90"; fi
  $PRIO "$EMU" --bus "$BUSES" --robot "$CONFIG/can/b1-z1.toml" --watchdog-ms 60000 --q0 "$Q0" --position-servo \
    > "$TMP/emulator$r.log" 2>&1 &
  EPIDS="$EPIDS $!"
  i=0
  until grep -q ready "$TMP/emulator$r.log" 2>/dev/null; do
    i=$((i + 1)); [ $i -gt 600 ] && fail "emulator $r never reported ready"
    sleep 0.05
  done
  r=$((r + 1))
done

CHECKED=$ROBOTS  # robots whose buses are checked
case $MODE in
  run) CMD=run ;;
  launch|killed)
    CMD=launch
    # The robots' subproblems answer over UDP multicast on the loopback device (the VM has
    # no other network; natively the host's route is used).
    if [ "$TRANSPORT" = vcan ]; then
      ip link set dev lo multicast on 2>/dev/null
      ip route add 224.0.0.0/4 dev lo 2>/dev/null
    fi ;;
  wall|wall-mirror|wall-drift)
    [ "$TRANSPORT" = unix ] || fail "wall needs unix buses (the qemu tier cannot run in real time)"
    CMD=launch ;;
  *) fail "mode must be run, launch, killed, wall, wall-mirror or wall-drift, got $MODE" ;;
esac
if [ "$MODE" = killed ]; then
  [ "$ROBOTS" = 2 ] || fail "killed needs 2 robots"
  CHECKED=1
fi
CLOCK=sim
[ $WALL = 1 ] && CLOCK="wall --rt"
[ $MIRROR = 1 ] && CLOCK="wall --rt --mirror-ports --log $TMP/run.csv"
# wall-drift: every robot's computer clock gains 400 µs/s from the run's start (fault
# injection), 4× a poor free-running crystal; team time must follow it.
DRIFT_PPM=400
[ "$MODE" = wall-drift ] && CLOCK="$CLOCK --clock-drift-ppm $DRIFT_PPM"
# shellcheck disable=SC2086  # CLOCK is two words in wall mode
"$ACLM" "$CMD" --hal can --clock $CLOCK --scenario "$SCENARIO" --config-dir "$CONFIG" --duration "$DURATION" \
  --can-interfaces "$ALL" --lcm-url memq:// --allow-non-rt > "$TMP/aclm.log" 2>&1 &
APID=$!
# Until robot 1 carries (or the launch ends first: a failure).
wait_for_carry() {
  i=0
  until grep -q "robot 1: ready -> carry" "$TMP/aclm.log" 2>/dev/null; do
    kill -0 "$APID" 2>/dev/null || fail "the launch ended before robot 1 carried"
    i=$((i + 1)); [ $i -gt 6000 ] && fail "robot 1 did not carry within 300 s"
    sleep 0.05
  done
}
if [ $MIRROR = 1 ]; then
  # Once the team carries, no part maps shared memory (the coordinator's nor the robots').
  wait_for_carry
  # The launcher's children (a scan of all of /proc takes seconds on a busy host).
  nparts=0
  late_cmd=""
  for p in $(cat /proc/"$APID"/task/*/children 2>/dev/null); do
    c=$(tr '\000' ' ' < "/proc/$p/cmdline" 2>/dev/null)
    case "$c" in
      *" run --robot "*|*" coordinate "*)
        nparts=$((nparts + 1))
        if grep -q "/dev/shm/" "/proc/$p/maps" 2>/dev/null; then fail "a part maps shared memory: $c"; fi ;;
    esac
    case "$c" in *" run --robot 0 "*) late_cmd=/proc/$p/cmdline ;; esac
  done
  expect "parts found in /proc, none mapping shared memory" "$nparts" $((ROBOTS + 1))
  # A late robot 0 (robot 0's part's own command line, run again: a restarted process) is
  # refused by the formed team at once, before it opens a bus; the team goes on (the checks
  # below: no fault, every part exits 0).
  [ -n "$late_cmd" ] || fail "robot 0's part was not found in /proc"
  # (its argv[0] is the launcher's name for it: the binary is this test's)
  tr '\000' '\n' < "$late_cmd" | tail -n +2 > "$TMP/late.args"
  late_rc=0
  # shellcheck disable=SC2046  # one word per line of the saved command line
  (IFS='
'; exec timeout 60 "$ACLM" $(cat "$TMP/late.args")) > "$TMP/late.log" 2>&1 || late_rc=$?
  cat "$TMP/late.log"
  [ "$late_rc" -ne 0 ] || fail "a late robot 0 process exited 0 (it was not refused)"
  [ "$late_rc" -ne 124 ] || fail "a late robot 0 process was not refused within 60 s"
  grep -q "forming the team: refused by the coordinator: " "$TMP/late.log" ||
    fail "a late robot 0 process was not refused by the formed team"
  if grep -q "motors active\|CAN readings\|activat" "$TMP/late.log"; then fail "the late process reached its buses"; fi
  echo "ok: a late robot 0 process was refused by the formed team (exit $late_rc), its buses untouched"
fi
if [ "$MODE" = killed ]; then
  wait_for_carry
  victim=""
  for d in /proc/[0-9]*; do
    c=$(tr '\000' ' ' < "$d/cmdline" 2>/dev/null)
    case "$c" in *" run --robot 1 "*"--bus aclm-team-$APID "*) victim=${d#/proc/} ;; esac
  done
  [ -n "$victim" ] || fail "robot 1's process was not found in /proc"
  kill -9 "$victim"
  echo "ok: robot 1's process ($victim) killed with SIGKILL"
fi
wait "$APID"
rc=$?
ercs=""
for p in $EPIDS; do
  kill -TERM "$p"
  wait "$p"
  ercs="$ercs$?"
done
EPIDS=""
cat "$TMP/aclm.log"
cat "$TMP"/emulator*.log
A="$TMP/aclm.log"
if [ "$MODE" = killed ]; then
  [ "$rc" -ne 0 ] || fail "the launch exited 0 although robot 1's process was killed"
  echo "ok: the launch exited $rc (a part was killed)"
  grep -q "the robot 1 part ended (killed by .*the team goes on without it" "$A" ||
    fail "the launcher did not say that robot 1's part is gone and the team goes on"
  echo "ok: the launcher named robot 1 and the team went on"
  grep -q "robot 0: carry -> ready (" "$A" || fail "robot 0 did not hold (carry -> ready)"
  echo "ok: robot 0 holds ($(grep "robot 0: carry -> ready (" "$A" | head -n 1 | sed 's/.*ready (//'))"
  grep -q "aclm\[robot 0\]: .* final mode ready;" "$A" || fail "robot 0's final mode is not ready"
  echo "ok: robot 0 ends in ready"
  n=$(grep "aclm\[sim\]: .* control periods of the CAN lockstep" "$A" | sed 's/.* s, \([0-9]*\) control periods.*/\1/')
  expect "the clock part's periods (the run reached its duration)" "$n" "$(awk "BEGIN { print int($DURATION * 500) }")"
else
  expect "aclm exit status" "$rc" 0
fi
zeros=""
r=0
while [ $r -lt "$ROBOTS" ]; do zeros="${zeros}0"; r=$((r + 1)); done
expect "emulator exit statuses" "$ercs" "$zeros"
grep -q "robot(s), hal can, clock ${CLOCK%% *}" "$A" || fail "no run header"
expect "robots driven" "$(grep -c "motors deactivated" "$A")" "$CHECKED"
if [ "$MODE" = launch ] || [ $WALL = 1 ]; then
  if [ $MIRROR = 1 ]; then
    grep -q "aclm\[coordinator\]: no team bus (--mirror-ports): every robot's start heard" "$A" ||
      fail "the coordinator's part did not take the team's start from the robots' mirrors"
    echo "ok: the coordinator's part is off the bus (its start from the robots' mirrors)"
    grep -q "none on a shared bus (port mirrors)" "$A" || fail "the launcher started parts on a shared bus"
    r=0
    while [ $r -lt "$ROBOTS" ]; do
      grep -q "aclm\[robot $r\]: the team's start, in team time" "$A" || fail "robot $r did not take the team's start"
      r=$((r + 1))
    done
    echo "ok: every robot's part started its run time at the team's start (team time)"
    # --log: each robot's part writes its own robot's rows (PATH.robot-I.csv), one per period.
    r=0
    while [ $r -lt "$ROBOTS" ]; do
      f="$TMP/run.robot-$r.csv"
      [ -f "$f" ] || fail "robot $r's part wrote no --log ($f)"
      head -n 1 "$f" | grep -q "^t,r${r}_true_x," || fail "robot $r's --log is not its own robot's: $(head -c 80 "$f")"
      n=$(($(wc -l < "$f") - 1))
      [ "$n" -ge $((DURATION * 500 - 25)) ] || fail "robot $r's --log has $n rows for $DURATION s"
      col=$(head -n 1 "$f" | tr ',' '\n' | grep -n "^r${r}_mode$" | cut -d: -f1)
      cut -d, -f"$col" "$f" | grep -q "^carry$" || fail "robot $r never carries in its --log"
      # (the refused late robot 0 ran with the same --log: truncating it would leave NULs)
      tr -d '\000' < "$f" | cmp -s - "$f" || fail "robot $r's --log has NUL bytes (truncated by another process?)"
      echo "ok: robot $r's part wrote its own --log ($n rows, carry in it)"
      r=$((r + 1))
    done
    # The refused late process never sent on the team's ports (its mirror starts once formed).
    grep -q "aclm\[coordinator\]: port mirror: .* 0 other sender" "$A" ||
      fail "the coordinator's mirror heard another sender on a robot's port (the late process)"
    echo "ok: no other sender on the robots' ports"
    if [ "$MODE" = wall-drift ]; then
      # Team time follows the drifting clocks: the gain is seen by the coordinator's probes,
      # the robots' run times are slewed by it, and less than 0.5 ms of it is left.
      coord=$(grep "aclm\[coordinator\]: team time: since the forming" "$A") || fail "no team-time line of the coordinator"
      echo "$coord"
      r=0
      while [ $r -lt "$ROBOTS" ]; do
        line=$(grep "aclm\[robot $r\]: team time: " "$A") || fail "no team-time line of robot $r"
        echo "$line"
        gained=$(echo "$line" | sed -n 's/.*injected drift +[0-9]* ppm gained \([-+0-9.]*\) ms, left \([-+0-9.]*\) ms.*/\1/p')
        left=$(echo "$line" | sed -n 's/.*, left \([-+0-9.]*\) ms.*/\1/p')
        seen=$(echo "$coord" | sed -n "s/.*robot $r's clock moved \([-+0-9.]*\) ms.*/\1/p")
        [ -n "$gained" ] && [ -n "$left" ] && [ -n "$seen" ] || fail "robot $r's team-time numbers were not found"
        # The gain is about DRIFT_PPM × the run (the run's start to its end): at least half of it.
        awk "BEGIN { exit !($gained >= 0.5 * $DRIFT_PPM * 1e-3 * $DURATION) }" ||
          fail "robot $r's clock gained only $gained ms"
        awk "BEGIN { d = $left; exit !(d < 0.5 && d > -0.5) }" || fail "robot $r's run time is $left ms off team time"
        awk "BEGIN { d = $seen - $gained; exit !(d < 0.5 && d > -0.5) }" ||
          fail "the coordinator saw robot $r's clock move $seen ms, it gained $gained ms"
        echo "ok: robot $r's clock gained $gained ms, the coordinator saw $seen ms, $left ms left after the slew"
        r=$((r + 1))
      done
    fi
  elif [ $WALL = 1 ]; then
    grep -q "aclm\[sim\]: --hal can --clock wall: nothing to step" "$A" || fail "the simulator's part stepped something"
    echo "ok: no part steps the others (each on its own clock)"
  else
    grep -q "aclm\[sim\]: .* control periods of the CAN lockstep" "$A" || fail "no summary of the clock part"
    echo "ok: the clock part's summary"
  fi
  r=0
  while [ $r -lt "$ROBOTS" ]; do
    grep -q "aclm\[robot $r\]: its subproblem here" "$A" || fail "robot $r's process solved no subproblem"
    echo "ok: robot $r's process solved its subproblem"
    r=$((r + 1))
  done
  grep "^aclm launch: " "$A" | tail -n 1 | grep -q "exit [1-9]\|killed\|not started" && fail "a part did not exit 0"
  echo "ok: every part exited 0"
fi
if grep -q -- "-> fault" "$A"; then fail "a robot went to fault"; fi
echo "ok: no fault transition"
# One period per 2 ms of simulated time, plus the handshake and the exit tick.
periods=$(awk "BEGIN { print int($DURATION * 500) }")
r=0
while [ $r -lt "$CHECKED" ]; do
  grep -q "robot $r: ready -> carry" "$A" || fail "robot $r never reached carry"
  echo "ok: robot $r reached carry"
  K="can robot $r:"
  TIMED="missing late duplicate deadline_misses imu_missing"  # real time: printed, not asserted
  [ $WALL = 1 ] || TIMED=""
  for k in missing late duplicate wrong_length unknown_id bad_frame tx_failures deadline_misses error_frames \
           bus_off damping_entries handshake_timeouts invalid_commands imu_missing; do
    case " $TIMED " in
      *" $k "*) echo "robot $r aclm $k = $(value "$A" "$K" $k) (real time: not asserted)" ;;
      *) expect "robot $r aclm $k" "$(value "$A" "$K" $k)" 0 ;;
    esac
  done
  expect "robot $r aclm handshakes" "$(value "$A" "$K" handshakes)" 1
  motors=$(value "$A" "$K" motors)
  ticks=$(value "$A" "$K" ticks)
  tx=$(value "$A" "$K" tx)
  replies=$(value "$A" "$K" replies)
  expect "robot $r aclm motors (19 joints, arm_2 on two)" "$motors" 20
  # On the wall clock a robot's loop starts a few periods before or after the team's common
  # start and ends when the coordinator's stop reaches it: 50 ms either way.
  need=$periods
  [ $WALL = 1 ] && need=$((periods - 25))
  [ "$ticks" -ge "$need" ] || fail "robot $r: aclm ticks $ticks < $need (periods $periods)"
  echo "ok: robot $r: $ticks ticks for $periods periods"
  if [ $WALL = 1 ]; then
    echo "robot $r aclm replies $replies of $((motors * ticks)), imu samples $(value "$A" "$K" imu_samples) of $ticks (real time: not asserted)"
  else
    expect "robot $r aclm replies (every motor, every tick)" "$replies" $((motors * ticks))
    expect "robot $r aclm imu samples (every tick)" "$(value "$A" "$K" imu_samples)" "$ticks"
  fi

  E="$TMP/emulator$r.log"
  S="summary"
  expect "robot $r emulator motors" "$(value "$E" "$S" motors)" 20
  expect "robot $r emulator motors left in motor mode" "$(value "$E" "$S" in_motor_mode)" 0
  for k in zeros watchdog_trips wrong_length unknown_id; do
    expect "robot $r emulator $k" "$(value "$E" "$S" $k)" 0
  done
  ecmd=$(value "$E" "$S" commands)
  eent=$(value "$E" "$S" enters)
  eexit=$(value "$E" "$S" exits)
  eimu=$(value "$E" "$S" imu_requests)
  expect "robot $r emulator frames received = aclm frames sent" $((ecmd + eent + eexit + eimu)) "$tx"
  erep=$(grep "motor frames" "$E" | sed 's/.*replies \([0-9]*\),.*/\1/')
  if [ $WALL = 1 ]; then
    [ "$erep" -ge "$replies" ] || fail "robot $r: aclm counted $replies replies, the emulator sent $erep"
    echo "ok: robot $r emulator sent $erep replies, aclm took $replies in time ($(value "$A" "$K" late) late)"
  else
    expect "robot $r emulator replies = aclm replies" "$erep" "$replies"
  fi
  [ "$eexit" -ge 20 ] || fail "robot $r: exit frames $eexit < 20"
  r=$((r + 1))
done
rm -rf "$TMP"
echo "PASS"
