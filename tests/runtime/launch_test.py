#!/usr/bin/env python3
"""`aclm launch`: the team in several processes on one host (docs/runtime.md, "The team in
several processes"). Each case runs the binary and checks what a user would see:

  hash    the launched team gives the one-process run's state hash (two-robots-flat-box and
          four-robots-steps-stretcher, 3 s, seed 3, sensor noise 1): the split changed nothing.
  goal    the default scenario launched to its end reaches the goal as `aclm run` does, with
          the same state hash.
  killed  a robot's process killed with SIGKILL mid-carry: the team goes on without it and
          holds (the other robot stands in ready, never faults, the payload stays off the
          ground), the run reaches its duration, the launcher names the part, exits non-zero
          and removes the team bus; the log goes on to the end with the lost robot's columns
          NaN and its mode "lost".
  late    a part that tries to join a formed team is refused, naming why, and the team's run
          is undisturbed (its hash equals the one-process run's).
  loss    5 % of the ADMM messages between the processes lost: the goal is reached, and the
          run repeats (the losses are seeded draws, marked to the receiver).
  sigint  SIGINT to the launcher goes to the coordinator, whose supervisor runs the team's stop
          sequence; every part exits 0, long before the run's duration, and every part but
          the simulator's writes its black box for the signal.
  blackbox a fault drill (robot 0's drivers latch a fault at 2 s) with `--blackbox DIR/team.bin`:
          the coordinator's part and each robot's part write their own box (team.coordinator.bin,
          team.robot-I.bin; the simulator's none), all for the coordinator's fault trigger, and
          each holds the one-process box's records of its loop, record for record.
  telemetry with LCM on (a private multicast port): lcm-logger records the launched team; every
          robot's state and its WBC loop's timing come from that robot's part (its summary
          counts what it published), the plan and the MPC's timing from the coordinator's: every
          channel the one-process run publishes.
  wall    `--clock wall --rt`: every part runs on its own timer in real time (the run lasts its
          duration in wall time, the simulator steps every period, each robot's loop runs its
          own 500 Hz), the team stands up and carries, nothing faults, every part exits 0. The
          deadline misses are printed, not asserted (the machine's load decides them).
  mirror  `--clock wall --rt --mirror-ports`: the coordinator's part keeps robot i's ports on a bus
          in its own heap, mirrored to each robot's part over UDP (docs/deployment.md, port
          mirrors); the team stands up and carries, nothing faults, every part exits 0, each
          mirror applied values and refused none, each robot's part opened windows it heard
          only through its mirror; again with 5 % of every mirror's datagrams dropped
          (`--mirror-loss 0.05`): the team still carries without a fault. `--mirror-ports` in
          lockstep and in one process is refused.
  mirror_killed `--clock wall --rt --mirror-ports`: the coordinator's part maps no shared memory
          (its /proc maps, against a robot's part that does), takes the team's start from the
          robots' mirrors; robot 1's part SIGKILLed mid-carry is declared lost by the
          coordinator from its mirror's silence, the team holds (robot 0 in ready, no fault, the
          payload off the ground), the run reaches its duration.
  mirror_coordinator_killed the same, the coordinator's part SIGKILLed mid-carry: no supervisor
          is left, each robot's part holds on its own (carry -> ready once its plan is just over
          2 x plan_stale_after old). Then robot 1's part gets SIGTERM: it asks for the team's
          stop, nobody answers, 2 s later it damps on its own and ends early; robot 0 holds on
          in ready, the payload stays off the ground, the simulator runs to the end and every
          remaining part exits 0.
  robot_sigterm `--mirror-ports`: robot 1's part SIGTERMed mid-carry asks the coordinator's
          part for the team's stop sequence: both robots go carry -> damping (operator stop),
          the run ends early, every part exits 0.
  outputs `--log` of the launched team (written by the coordinator's part from every part's
          rows on the team bus) is byte for byte the one-process run's CSV; `--plot` (the
          coordinator's) and `--render` (the simulator's) are written.

Usage: launch_test.py ACLM CASE
"""

import os
import re
import signal
import subprocess
import sys
import tempfile
import threading
import time

PROGRESS = re.compile(r"^\s*t =\s*([0-9.]+) s")
HASH = re.compile(r"state_hash=([0-9a-f]{16})")
GOAL = re.compile(r"goal error ([0-9.]+) m")
COMMON = ["--no-telemetry", "--seed", "3", "--noise", "1", "--hash"]


def fail(msg):
    print("FAIL: " + msg)
    sys.exit(1)


def run(cmd, timeout=600):
    print("$ " + " ".join(cmd), flush=True)
    p = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, timeout=timeout)
    return p.returncode, p.stdout


def one_hash(out, what):
    found = HASH.findall(out)
    if len(found) != 1:
        fail("%s printed %d state hashes, expected 1:\n%s" % (what, len(found), out))
    return found[0]


class Launch:
    """An `aclm launch` in the background, its output read line by line."""

    def __init__(self, aclm, args, bus):
        self.bus = bus
        self.cmd = [aclm, "launch", "--bus", bus] + args
        print("$ " + " ".join(self.cmd), flush=True)
        self.p = subprocess.Popen(self.cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        self.lines = []
        self.t_seen = -1.0
        self.cv = threading.Condition()
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self):
        for line in self.p.stdout:
            with self.cv:
                self.lines.append(line)
                m = PROGRESS.match(line)
                if m:
                    self.t_seen = float(m.group(1))
                self.cv.notify_all()

    def wait_for_time(self, t, timeout=240.0):
        with self.cv:
            if not self.cv.wait_for(lambda: self.t_seen >= t or self.p.poll() is not None, timeout):
                fail("no progress line for t = %.1f s within %.0f s" % (t, timeout))
            if self.t_seen < t:
                fail("the launch ended before t = %.1f s:\n%s" % (t, "".join(self.lines)))

    def wait(self, timeout):
        try:
            rc = self.p.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.p.kill()
            self.p.wait()
            time.sleep(0.2)
            with self.cv:
                fail("the launch did not end within %.0f s:\n%s" % (timeout, "".join(self.lines)))
        time.sleep(0.2)  # the reader thread takes the last lines
        with self.cv:
            return rc, "".join(self.lines)


def find_pid(bus, match):
    """The pid of the process whose argv holds `--bus BUS` and passes match(argv), from /proc."""
    for d in os.listdir("/proc"):
        if not d.isdigit():
            continue
        try:
            with open("/proc/%s/cmdline" % d, "rb") as f:
                argv = f.read().split(b"\0")
        except OSError:
            continue
        if b"--bus" in argv and bus.encode() in argv and match(argv):
            return int(d)
    return None


def part_pid(bus, robot):
    """The pid of `aclm run --robot ROBOT --bus BUS`."""
    def match(argv):
        return b"--robot" in argv and argv.index(b"--robot") + 1 < len(argv) and \
            argv[argv.index(b"--robot") + 1] == str(robot).encode()
    return find_pid(bus, match)


def coordinator_pid(bus):
    """The pid of `aclm coordinate --bus BUS`."""
    return find_pid(bus, lambda argv: len(argv) > 1 and argv[1] == b"coordinate")


def signal_part(pid, what, sig):
    """Sends `sig` to the part found as `pid` (None: it was not found, a failure)."""
    if pid is None:
        fail("%s was not found in /proc" % what)
    os.kill(pid, sig)


def wall_mirror_args(duration):
    """A launch in real time with the ports mirrored, seed 3, noise 1, no telemetry."""
    return ["--clock", "wall", "--rt", "--duration", "%g" % duration, "--mirror-ports", "--no-telemetry",
            "--seed", "3", "--noise", "1"]


def maps_bus(pid, bus):
    """Whether process `pid` has the team bus /dev/shm/BUS mapped."""
    with open("/proc/%d/maps" % pid) as f:
        return any(line.rstrip().endswith("/dev/shm/" + bus) for line in f)


def case_hash(aclm):
    # Two and four robots; the payload identified online (the identified model reaches the
    # robots' processes in their windows); the simple reference source (no MPC); obstacles.
    for scenario, extra in [("two-robots-flat-box", []), ("four-robots-steps-stretcher", []),
                            ("two-robots-flat-box", ["--identify-payload"]),
                            ("two-robots-flat-box", ["--planner", "reference"]),
                            ("two-robots-obstacle-course-box", [])]:
        args = ["--scenario", scenario, "--duration", "3"] + extra + COMMON
        rc1, out1 = run([aclm, "run", "--no-outputs", "--quiet"] + args)
        rc2, out2 = run([aclm, "launch"] + args)
        if rc1 != 0 or rc2 != 0:
            fail("exit codes: run %d, launch %d\n%s\n%s" % (rc1, rc2, out1, out2))
        # The team formed over UDP before its first solve (the MPC's parts: not with the
        # reference source), every robot's clock measured.
        if "--planner" not in extra:
            m = re.search(r"aclm\[coordinator\]: team formed over UDP in [0-9.]+ s; clock offsets:(.*)", out2)
            if m is None:
                fail("%s: the coordinator did not form the team over UDP" % scenario)
            robots = len(re.findall(r"aclm\[robot \d+\]: joined the team over UDP", out2))
            if robots != m.group(1).count("robot ") or robots < 2:
                fail("%s: %d robot parts joined, the coordinator measured %d clocks" % (scenario, robots, m.group(1).count("robot ")))
        h1, h2 = one_hash(out1, "aclm run"), one_hash(out2, "aclm launch")
        print("%s: one process %s, launched %s" % (scenario, h1, h2))
        if h1 != h2:
            fail("%s: the launched team's state hash %s differs from the one-process run's %s" % (scenario, h2, h1))


def case_goal(aclm):
    rc1, out1 = run([aclm, "run", "--no-outputs"] + COMMON)
    rc2, out2 = run([aclm, "launch"] + COMMON)
    print(out2)
    if rc1 != 0 or rc2 != 0:
        fail("exit codes: run %d, launch %d" % (rc1, rc2))
    g = GOAL.findall(out2)
    if len(g) != 1:
        fail("the launch printed %d goal errors" % len(g))
    if float(g[0]) > 0.05:
        fail("the launched team ended %s m from the goal (at most 0.05 m)" % g[0])
    if one_hash(out1, "aclm run") != one_hash(out2, "aclm launch"):
        fail("the launched team's state hash differs from the one-process run's")


def case_killed(aclm):
    bus = "aclm-test-killed-%d" % os.getpid()
    log = os.path.join(tempfile.mkdtemp(prefix="aclm-launch-killed-"), "run.csv")
    la = Launch(aclm, ["--duration", "8", "--log", log] + COMMON, bus)
    la.wait_for_time(2.0)
    signal_part(part_pid(bus, 1), "robot 1's part", signal.SIGKILL)
    t0 = time.monotonic()
    rc, out = la.wait(timeout=300)
    print(out)
    print("the launch ended %.1f s after the kill" % (time.monotonic() - t0))
    if rc == 0:
        fail("the launch exited 0 although robot 1's part was killed")
    if "the robot 1 part ended (killed by" not in out or "the team goes on without it" not in out:
        fail("the launcher did not say that robot 1's part is gone and the team goes on")
    # The team holds: robot 0 leaves carry for ready (it stands, holding its pose and the
    # payload), never faults, and the run reaches its duration.
    # Whichever of the link rules (degraded: its iterates miss; silent) or the stale plan
    # sees the loss first.
    if not re.search(r"robot 0: carry -> ready \((stale plan|link silent|link degraded: robot 1)", out):
        fail("robot 0 did not hold (carry -> ready on a stale plan, a silent or a degraded link)")
    m = re.search(r"aclm\[robot 0\]: \d+ cycles, final mode (\S+);", out)
    if m is None or m.group(1) != "ready":
        fail("robot 0's final mode is %s, expected ready" % (m.group(1) if m else "missing"))
    if "fault" in re.sub(r"NaN commands|estimator faults", "", out.split("aclm[coordinator]")[-1].split("\n")[0]):
        fail("a robot faulted")
    m = re.search(r"aclm\[sim\]: ([0-9.]+) s, \d+ control periods", out)
    if m is None or float(m.group(1)) < 7.99:
        fail("the run did not reach its duration")
    # Nothing falls: robot 1's drivers go to damping (their watchdog), it sits down; robot 0
    # keeps the payload up on its side, the box stays off the ground (its centre 0.15 m above
    # the ground when it rests there).
    m = re.search(r"aclm\[sim\]: goal: payload at \(([-0-9.]+), ([-0-9.]+), ([-0-9.]+)\)", out)
    if m is None or float(m.group(3)) < 0.3:
        fail("the payload came down to %s m" % (m.group(3) if m else "?"))
    print("payload centre at the end %.3f m above the ground" % float(m.group(3)))
    # The log goes on to the end of the run: robot 1's columns from its loss on are NaN with
    # the mode "lost" (the merge does not wait for rows that no longer come), robot 0's go on.
    with open(log) as f:
        lines = f.read().splitlines()
    header, rows = lines[0].split(","), [r.split(",") for r in lines[1:]]
    m0, m1 = header.index("r0_mode"), header.index("r1_mode")
    last_t = float(rows[-1][0]) if rows else -1.0
    lost = [float(r[0]) for r in rows if r[m1] == "lost"]
    print("the log's last row at %.3f s (%d rows); robot 1 lost from %s s" %
          (last_t, len(rows), "%.3f" % lost[0] if lost else "-"))
    if last_t < 7.9:
        fail("the log ends at %.3f s, before the run's end (8 s)" % last_t)
    if not lost or lost[0] < 1.9 or len(lost) != sum(1 for r in rows if float(r[0]) >= lost[0]):
        fail("robot 1's columns are not 'lost' from the kill at ~2 s to the end")
    if any(r[m0] == "lost" for r in rows) or rows[-1][m0] != "ready":
        fail("robot 0's rows do not go on to the end in ready")
    if abs(len(rows) - 8.0 * 500) > 2:
        fail("the log has %d rows, expected one per period of the 8 s run" % len(rows))
    if os.path.exists("/dev/shm/" + bus):
        fail("the team bus /dev/shm/%s was left behind" % bus)


def case_late(aclm):
    bus = "aclm-test-late-%d" % os.getpid()
    args = ["--duration", "4"] + COMMON
    la = Launch(aclm, args, bus)
    la.wait_for_time(1.0)
    rc, out = run([aclm, "run", "--robot", "0", "--bus", bus] + args, timeout=60)
    print(out)
    if rc == 0 or "its team is formed and running" not in out:
        fail("a late robot part was not refused as joining a formed team (exit %d)" % rc)
    rc, out = run([aclm, "coordinate", "--bus", bus, "--seed", "4"] + args[:2], timeout=60)
    print(out)
    if rc == 0 or "refused" not in out:
        fail("a coordinator with other options was not refused (exit %d)" % rc)
    rc_l, out_l = la.wait(timeout=300)
    rc1, out1 = run([aclm, "run", "--no-outputs", "--quiet"] + args)
    if rc_l != 0 or rc1 != 0:
        fail("exit codes: launch %d, run %d\n%s" % (rc_l, rc1, out_l))
    if one_hash(out_l, "aclm launch") != one_hash(out1, "aclm run"):
        fail("the team's run was disturbed by the refused parts (its state hash differs)")


def case_sigint(aclm):
    bus = "aclm-test-sigint-%d" % os.getpid()
    box = os.path.join(tempfile.mkdtemp(prefix="aclm-launch-sigint-"), "box.bin")
    la = Launch(aclm, ["--duration", "60", "--blackbox", box] + COMMON, bus)
    la.wait_for_time(2.0)
    t0 = time.monotonic()
    la.p.send_signal(signal.SIGINT)
    rc, out = la.wait(timeout=60)
    print(out)
    if rc != 0:
        fail("the launch exited %d after SIGINT (the stop sequence ends every part with 0)" % rc)
    if "the coordinator stops the team" not in out:
        fail("the launcher did not hand the signal to the coordinator")
    seen = max(float(m.group(1)) for m in map(PROGRESS.match, out.splitlines()) if m)
    if seen > 20.0:
        fail("the run went on to t = %.0f s after SIGINT at about 2 s" % seen)
    print("stopped %.1f s after SIGINT, last progress line t = %.1f s" % (time.monotonic() - t0, seen))
    # The coordinator's box and, from its trigger, every robot's part's: reason signal.
    for p in ("coordinator", "robot-0", "robot-1"):
        path = box[:-len(".bin")] + ".%s.bin" % p
        rc, summary = run([aclm, "blackbox", path])
        if rc != 0 or "reason signal" not in summary:
            fail("the %s part's black box %s is missing or not the signal's:\n%s" % (p, path, summary))


def case_loss(aclm):
    """5 % of the ADMM messages between the processes lost (a seeded draw per message, both
    directions): the team reaches the goal, and the lossy run repeats (same state hash)."""
    args = COMMON + ["--link-loss", "0.05"]
    hashes = []
    for attempt in range(2):
        rc, out = run([aclm, "launch"] + args)
        print(out)
        if rc != 0:
            fail("the launch with 5 %% loss exited %d" % rc)
        g = GOAL.findall(out)
        if len(g) != 1 or float(g[0]) > 0.05:
            fail("with 5 %% loss the team ended %s m from the goal (at most 0.05 m)" % (g[0] if g else "?"))
        lost = [int(x) for x in re.findall(r"couplings answered \(\d+ stale, (\d+) lost\)", out)]
        if len(lost) != 2 or min(lost) == 0:
            fail("the robots did not report lost couplings: %s" % lost)
        hashes.append(one_hash(out, "aclm launch"))
    if hashes[0] != hashes[1]:
        fail("two lossy runs differ: %s, %s" % tuple(hashes))


def case_outputs(aclm):
    d = tempfile.mkdtemp(prefix="aclm-launch-outputs-")
    one, launched = os.path.join(d, "one.csv"), os.path.join(d, "launched.csv")
    plot, render = os.path.join(d, "launched-plot.png"), os.path.join(d, "launched.png")
    args = ["--scenario", "two-robots-flat-box", "--duration", "3"] + COMMON
    rc1, out1 = run([aclm, "run", "--quiet", "--log", one] + args)
    rc2, out2 = run([aclm, "launch", "--log", launched, "--plot", plot, "--render", render] + args)
    print(out2)
    if rc1 != 0 or rc2 != 0:
        fail("exit codes: run %d, launch %d" % (rc1, rc2))
    with open(one, "rb") as f:
        a = f.read()
    with open(launched, "rb") as f:
        b = f.read()
    rows = a.count(b"\n") - 1
    print("one process: %d bytes, %d rows; launched: %d bytes" % (len(a), rows, len(b)))
    if rows < 1500:
        fail("the one-process log has %d rows, expected 1500 (3 s at 500 Hz)" % rows)
    if a != b:
        fail("the launched team's log differs from the one-process run's")
    for path in (plot, render):
        with open(path, "rb") as f:
            if f.read(8) != b"\x89PNG\r\n\x1a\n":
                fail("%s is not a PNG" % path)
    print("the log is the one-process run's, byte for byte; plot and render written")


def blackbox_rows(aclm, path, prefix, robot=None):
    """The box's CSV rows (aclm blackbox --csv), robot ROBOT's only, or the MPC's; its summary."""
    rc, out = run([aclm, "blackbox", path, "--csv", prefix])
    if rc != 0:
        fail("aclm blackbox %s exited %d:\n%s" % (path, rc, out))
    rows = []
    with open(prefix + (".wbc.csv" if robot is not None else ".mpc.csv")) as f:
        for line in f:
            if line.startswith("#") or line.startswith("robot,") or line.startswith("t,"):
                continue
            if robot is None:
                rows.append(",".join(line.split(",")[:7]))  # not the solve times (wall clock)
            elif line.startswith("%d," % robot):
                rows.append(line)
    return rows, out


def case_blackbox(aclm):
    d = tempfile.mkdtemp(prefix="aclm-launch-blackbox-")
    one, team = os.path.join(d, "one.bin"), os.path.join(d, "team.bin")
    args = ["--duration", "4", "--drill-hal-fault-at", "2.0"] + COMMON
    rc1, out1 = run([aclm, "run", "--quiet", "--no-outputs", "--blackbox", one] + args)
    rc2, out2 = run([aclm, "launch", "--blackbox", team] + args)
    print(out2)
    if rc1 == 0 or rc2 == 0:
        fail("the fault drill exited 0 (run %d, launch %d): a robot's fault ends a run non-zero" % (rc1, rc2))
    if one_hash(out1, "aclm run") != one_hash(out2, "aclm launch"):
        fail("the launched team's state hash differs from the one-process run's")
    robots = 2
    parts = ["coordinator"] + ["robot-%d" % i for i in range(robots)]
    for p in parts:
        path = os.path.join(d, "team.%s.bin" % p)
        if ("black box written: " + path) not in out2:
            fail("the %s part did not say it wrote %s" % (p, path))
    for stray in ("team.bin", "team.sim.bin"):
        if os.path.exists(os.path.join(d, stray)):
            fail("%s was written (the simulator's part records nothing, no part writes the bare name)" % stray)
    mpc_one, _ = blackbox_rows(aclm, one, os.path.join(d, "one"))
    mpc_team, summary = blackbox_rows(aclm, os.path.join(d, "team.coordinator.bin"), os.path.join(d, "co"))
    if "reason fault, robot 0 at 2.0" not in summary or "0 robot(s)" not in summary:
        fail("the coordinator's box does not name robot 0's fault, or records robots:\n" + summary)
    n = min(len(mpc_one), len(mpc_team))
    if n < 200 or mpc_one[:n] != mpc_team[:n]:
        fail("the coordinator's MPC records differ from the one-process box's (%d and %d solves)" %
             (len(mpc_one), len(mpc_team)))
    print("coordinator: %d solves, the one-process box's" % n)
    for i in range(robots):
        wbc_one, _ = blackbox_rows(aclm, one, os.path.join(d, "one"), i)
        wbc_team, summary = blackbox_rows(aclm, os.path.join(d, "team.robot-%d.bin" % i), os.path.join(d, "r%d" % i), i)
        if "reason fault, robot 0 at 2.0" not in summary or "mpc: not recorded by this part" not in summary:
            fail("robot %d's box does not name robot 0's fault, or claims MPC records:\n%s" % (i, summary))
        if "robot %d: " % (1 - i) in summary:
            fail("robot %d's box holds the other robot's cycles:\n%s" % (i, summary))
        n = min(len(wbc_one), len(wbc_team))
        # Both reach past the fault (2 s) and its half second.
        if n < 1200 or wbc_one[:n] != wbc_team[:n]:
            fail("robot %d's records differ from the one-process box's (%d and %d cycles)" %
                 (i, len(wbc_one), len(wbc_team)))
        print("robot %d: %d cycles, the one-process box's" % (i, n))


def lcm_channels(path):
    """Messages per channel of an LCM log file (the format of lcm-logger: per event a 28-byte
    big-endian header — magic, event number, timestamp, channel and data lengths)."""
    import struct
    with open(path, "rb") as f:
        b = f.read()
    counts, i = {}, 0
    while i + 28 <= len(b):
        magic, _, _, clen, dlen = struct.unpack(">IqqII", b[i:i + 28])
        if magic != 0xEDA1DA01:
            fail("%s is not an LCM log at byte %d" % (path, i))
        ch = b[i + 28:i + 28 + clen].decode()
        counts[ch] = counts.get(ch, 0) + 1
        i += 28 + clen + dlen
    return counts


def logged_run(cmd, url, log):
    logger = subprocess.Popen(["lcm-logger", "--lcm-url=" + url, "-q", "-f", log],
                              stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT)
    time.sleep(0.5)  # subscribed before the run publishes
    try:
        rc, out = run(cmd)
    finally:
        time.sleep(0.5)
        logger.send_signal(signal.SIGINT)
        logger.wait(timeout=10)
    return rc, out, lcm_channels(log)


def case_telemetry(aclm):
    d = tempfile.mkdtemp(prefix="aclm-launch-telemetry-")
    url = "udpm://239.255.76.67:%d?ttl=0" % (20000 + os.getpid() % 20000)
    args = ["--scenario", "two-robots-flat-box", "--duration", "3", "--lcm-url", url,
            "--seed", "3", "--noise", "1", "--hash"]
    rc1, out1, one = logged_run([aclm, "run", "--quiet", "--no-outputs"] + args, url, os.path.join(d, "one.lcmlog"))
    rc2, out2, team = logged_run([aclm, "launch"] + args, url, os.path.join(d, "team.lcmlog"))
    print(out2)
    print("one process: %s" % sorted(one.items()))
    print("launched:    %s" % sorted(team.items()))
    if rc1 != 0 or rc2 != 0:
        fail("exit codes: run %d, launch %d" % (rc1, rc2))
    if one_hash(out1, "aclm run") != one_hash(out2, "aclm launch"):
        fail("the launched team's state hash differs from the one-process run's")
    for i in range(2):
        m = re.search(r"aclm\[robot %d\]: telemetry: (\d+) messages published, 0 failures" % i, out2)
        if m is None or int(m.group(1)) == 0:
            fail("robot %d's part published no telemetry" % i)
    if not re.search(r"aclm\[coordinator\]: telemetry: [1-9]\d* messages published, 0 failures", out2):
        fail("the coordinator's part published no telemetry")
    # Every channel of the one-process run, as many messages of each as a run of that wall
    # time gives (the service publishes the newest value at its rate, in wall time).
    for ch in sorted(one):
        if ch == "LCM_SELF_TEST":
            continue
        if team.get(ch, 0) == 0:
            fail("the launched team published no %s (one process: %d)" % (ch, one[ch]))
    # Robot i's state and wbc-i's timing (loop i), the plan and the mpc's timing (loop 16).
    for ch in ("ACLM_ROBOT_STATE_0", "ACLM_ROBOT_STATE_1", "ACLM_TIMING_0", "ACLM_TIMING_1", "ACLM_PLAN",
               "ACLM_TIMING_16"):
        if team.get(ch, 0) < 20:
            fail("%s: %d messages from the launched team, expected a stream" % (ch, team.get(ch, 0)))
    print("every robot's state and timing from its part, the plan from the coordinator's")


def case_wall(aclm):
    duration = 6.0
    t0 = time.monotonic()
    rc, out = run([aclm, "launch", "--clock", "wall", "--rt", "--duration", "%g" % duration, "--no-telemetry",
                   "--seed", "3", "--noise", "1"])
    took = time.monotonic() - t0
    print(out)
    print("the launch took %.1f s of wall time" % took)
    if rc != 0:
        fail("the launch on the wall clock exited %d" % rc)
    if "clock wall" not in out:
        fail("the run header does not say clock wall")
    if took < duration:
        fail("the run took %.1f s of wall time, less than its %.0f s: not real time" % (took, duration))
    periods = int(duration * 500)
    if not re.search(r"aclm\[sim\]: %.2f s, %d control periods" % (duration, periods), out):
        fail("the simulator did not step every period of the run")
    for i in range(2):
        m = re.search(r"aclm\[robot %d\]: wbc-%d (\d+) iterations, (\d+) deadline misses" % (i, i), out)
        if m is None:
            fail("robot %d's part printed no loop line" % i)
        n = int(m.group(1))
        if not 0.9 * periods <= n <= 1.5 * periods:
            fail("robot %d's loop ran %d cycles in a %.0f s run (its own 500 Hz timer: about %d)" % (i, n, duration, periods))
        for want in ("robot %d: stand-up -> ready (stand-up done)" % i, "robot %d: ready -> carry" % i):
            if want not in out:
                fail("missing transition '%s'" % want)
    if "-> fault" in out or "teammate fault" in out:
        fail("a robot faulted on the wall clock")
    m = re.search(r"aclm\[coordinator\]: mpc (\d+) iterations, (\d+) deadline misses", out)
    if m is None:
        fail("the coordinator's part printed no mpc loop line")
    granted = "REFUSED" not in out and "not granted" not in out
    print("mpc: %s iterations, %s deadline misses (RT %s)" % (m.group(1), m.group(2), "granted" if granted else "refused"))


def case_mirror(aclm):
    # Refused where it cannot work: in lockstep, and in one process.
    rc, out = run([aclm, "launch", "--duration", "1", "--no-telemetry", "--mirror-ports"])
    print(out)
    if rc == 0 or "--mirror-ports needs --clock wall" not in out:
        fail("--mirror-ports in lockstep was not refused with the reason (exit %d)" % rc)
    rc, out = run([aclm, "run", "--duration", "1", "--no-telemetry", "--mirror-ports"])
    print(out)
    if rc == 0 or "mirrors the ports between the parts" not in out:
        fail("--mirror-ports in one process was not refused with the reason (exit %d)" % rc)
    duration = 6.0
    log = os.path.join(tempfile.mkdtemp(prefix="aclm-launch-mirror-"), "run.csv")
    rc, out = run([aclm, "launch"] + wall_mirror_args(duration) + ["--log", log])
    print(out)
    if rc != 0:
        fail("the launch with mirrored ports exited %d" % rc)
    # --log: the simulator's part writes it (the robots' rows are on the bus it shares with
    # them): every robot's columns and the payload's, carry in it, a row per period for which
    # every loop wrote one (each loop on its own timer: a robot loop's missed periods have no
    # row; at least 95 % of the periods).
    with open(log) as f:
        header = f.readline().rstrip("\n").split(",")
        rows = [line.rstrip("\n").split(",") for line in f]
    for col in ("r0_mode", "r1_mode", "payload_x"):
        if col not in header:
            fail("the mirrored launch's --log has no column %s" % col)
    if not 0.95 * duration * 500 <= len(rows) <= duration * 500:
        fail("the mirrored launch's --log has %d rows for %g s at 500 Hz" % (len(rows), duration))
    modes = {r[header.index("r1_mode")] for r in rows}
    if "carry" not in modes:
        fail("robot 1 never carries in the mirrored launch's --log (modes %s)" % sorted(modes))
    print("--log: %d rows, columns %d, robot 1's modes %s" % (len(rows), len(header), sorted(modes)))
    for i in range(2):
        for want in ("robot %d: stand-up -> ready (stand-up done)" % i, "robot %d: ready -> carry" % i):
            if want not in out:
                fail("missing transition '%s'" % want)
    if "-> fault" in out or "teammate fault" in out:
        fail("a robot faulted with mirrored ports")
    mirror = re.compile(r"aclm\[(coordinator|robot \d)\]: port mirror: (\d+) datagrams sent .*, (\d+) values applied, "
                        r"(\d+) repeats, (\d+) duplicates, (\d+) stale; refused: (\d+) wrong size, (\d+) other sender, "
                        r"(\d+) malformed, (\d+) other layout, (\d+) unknown port")
    seen = {}
    for m in mirror.finditer(out):
        seen[m.group(1)] = m
    for part in ("coordinator", "robot 0", "robot 1"):
        m = seen.get(part)
        if m is None:
            fail("the %s part printed no port mirror line" % part)
        if int(m.group(2)) == 0 or int(m.group(3)) == 0:
            fail("the %s part's mirror sent %s datagrams and applied %s values" % (part, m.group(2), m.group(3)))
        if any(int(m.group(k)) != 0 for k in range(7, 12)):
            fail("the %s part's mirror refused datagrams: %s" % (part, m.group(0)))
    # The coordinator heard every robot's receipts through its mirror, and each robot the windows.
    m = re.search(r"aclm\[coordinator\]: (\d+) solves \((\d+) failed\)", out)
    if m is None or int(m.group(1)) == 0:
        fail("the coordinator solved nothing")
    for i in range(2):
        w = re.search(r"aclm\[robot %d\]: its subproblem here: (\d+) windows" % i, out)
        if w is None or int(w.group(1)) == 0:
            fail("robot %d's part opened no window" % i)
    print("solves %s (%s failed); the deadline misses are the machine's" % (m.group(1), m.group(2)))
    if not re.search(r"aclm\[coordinator\]: no team bus \(--mirror-ports\): every robot's start heard", out):
        fail("the coordinator's part did not take the team's start from the robots' mirrors")
    if "4 parts: sim-serve, coordinate (off the bus: port mirrors)" not in out:
        fail("the launcher did not keep the coordinator's part off the team bus")
    # 5 % of every mirror's datagrams dropped: a lost value is replaced by the next, a lost mode
    # or window is repeated, and the team carries on without a fault.
    rc, out = run([aclm, "launch"] + wall_mirror_args(duration) + ["--mirror-loss", "0.05"])
    print(out)
    if rc != 0:
        fail("the launch with 5 %% of the mirrored datagrams lost exited %d" % rc)
    for i in range(2):
        if "robot %d: ready -> carry" % i not in out:
            fail("robot %d did not carry with 5 %% of the mirrored datagrams lost" % i)
    if "-> fault" in out or "teammate fault" in out:
        fail("a robot faulted with 5 % of the mirrored datagrams lost")
    dropped = re.findall(r"port mirror: \d+ datagrams sent \(.*\), (\d+) dropped", out)
    if len(dropped) != 3 or any(int(d) == 0 for d in dropped):
        fail("every part's mirror should have dropped datagrams: %s" % dropped)


def check_robot0_held_to_the_end(out, duration):
    """Robot 0 ends in ready, nothing faulted, the run reached its duration and the payload
    stayed off the ground (its centre 0.15 m above it when it rests there)."""
    m = re.search(r"aclm\[robot 0\]: \d+ cycles, final mode (\S+);", out)
    if m is None or m.group(1) != "ready":
        fail("robot 0's final mode is %s, expected ready" % (m.group(1) if m else "missing"))
    if "-> fault" in out or "teammate fault" in out:
        fail("a robot faulted")
    m = re.search(r"aclm\[sim\]: ([0-9.]+) s, \d+ control periods", out)
    if m is None or float(m.group(1)) < duration - 0.1:
        fail("the run did not reach its duration")
    m = re.search(r"aclm\[sim\]: goal: payload at \(([-0-9.]+), ([-0-9.]+), ([-0-9.]+)\)", out)
    if m is None or float(m.group(3)) < 0.3:
        fail("the payload came down to %s m" % (m.group(3) if m else "?"))
    print("payload centre at the end %.3f m above the ground" % float(m.group(3)))


def case_mirror_killed(aclm):
    # The coordinator's part off the team bus: it maps no shared memory (the robots' parts do),
    # it hears the team's start, the robots and the end only through its port mirror. A robot's
    # part killed mid-carry: the coordinator's mirror hears nothing from it for 10 x [link]
    # silence_after and declares it lost; the team holds, nothing falls, the run reaches its
    # duration.
    bus = "aclm-test-mkilled-%d" % os.getpid()
    duration = 8.0
    la = Launch(aclm, wall_mirror_args(duration), bus)
    la.wait_for_time(2.0)
    coordinator, robot0, robot1 = coordinator_pid(bus), part_pid(bus, 0), part_pid(bus, 1)
    if coordinator is None or robot0 is None or robot1 is None:
        fail("the coordinator's or a robot's part was not found in /proc")
    if maps_bus(coordinator, bus):
        fail("the coordinator's part maps the team bus /dev/shm/%s although --mirror-ports keeps it off" % bus)
    if not maps_bus(robot0, bus):
        fail("robot 0's part does not map /dev/shm/%s (the check would not see a mapping)" % bus)
    os.kill(robot1, signal.SIGKILL)
    rc, out = la.wait(timeout=300)
    print(out)
    if rc == 0:
        fail("the launch exited 0 although robot 1's part was killed")
    if not re.search(r"aclm\[coordinator\]: no team bus \(--mirror-ports\): every robot's start heard", out):
        fail("the coordinator's part did not take the team's start from the robots' mirrors")
    m = re.search(r"aclm\[coordinator\]: robot 1's part has sent nothing for ([0-9.]+) s \(port mirror\) at run "
                  r"time ([0-9.]+) s: lost", out)
    if m is None:
        fail("the coordinator's part did not declare robot 1 lost from its mirror's silence")
    print("robot 1 declared lost after %s s of silence, at run time %s s" % (m.group(1), m.group(2)))
    if not re.search(r"robot 0: carry -> ready \((stale plan|link silent|link degraded: robot 1)", out):
        fail("robot 0 did not hold (carry -> ready on a stale plan, a silent or a degraded link)")
    check_robot0_held_to_the_end(out, duration)
    if not re.search(r"aclm launch: sim exit 0, coordinator exit 0, robot 0 exit 0, robot 1 killed", out):
        fail("the other parts did not all exit 0")


def case_mirror_coordinator_killed(aclm):
    # The coordinator's part SIGKILLed mid-carry, off the bus: no supervisor is left to hold
    # the team, so each robot's part holds on its own once its plan is 2 x plan_stale_after
    # old; the payload stays up, the simulator runs to the end, the robots' parts end with it.
    bus = "aclm-test-mckilled-%d" % os.getpid()
    duration = 6.0
    la = Launch(aclm, wall_mirror_args(duration), bus)
    la.wait_for_time(2.0)
    signal_part(coordinator_pid(bus), "the coordinator's part", signal.SIGKILL)
    t0 = time.monotonic()
    # Robot 1's computer is then told to stop (SIGTERM): no coordinator runs the team's stop
    # sequence, so 2 s later its part damps on its own and ends; robot 0 holds on.
    time.sleep(1.0)
    signal_part(part_pid(bus, 1), "robot 1's part", signal.SIGTERM)
    rc, out = la.wait(timeout=300)
    print(out)
    print("the launch ended %.1f s after the kill" % (time.monotonic() - t0))
    if rc == 0:
        fail("the launch exited 0 although the coordinator's part was killed")
    if "the robots hold on their last plans until the run's end" not in out:
        fail("the launcher did not say that the robots hold on")
    if "aclm[robot 1]: SIGTERM: the team is asked to stop" not in out or \
            "aclm[robot 1]: no stop sequence 2 s after the signal: damping on its own" not in out:
        fail("robot 1's part did not ask for the team's stop and then damp on its own")
    m1 = re.search(r"aclm\[robot 1\]: (\d+) cycles, final mode (\S+);", out)
    m0 = re.search(r"aclm\[robot 0\]: (\d+) cycles, final mode (\S+);", out)
    if m0 is None or m1 is None or m1.group(2) != "damping" or int(m1.group(1)) >= int(m0.group(1)) - 250:
        fail("robot 1 should end early in damping (robot 0: %s, robot 1: %s)" % (m0 and m0.groups(), m1 and m1.groups()))
    for i in range(2):
        m = re.search(r"robot %d: carry -> ready \(its own hold: plan ([0-9.]+) s old" % i, out)
        if m is None:
            fail("robot %d did not hold on its own" % i)
        if not 0.2 <= float(m.group(1)) < 0.3:
            fail("robot %d held on a plan %s s old (expected just above 2 x 0.1 s)" % (i, m.group(1)))
    # Held by both until robot 1's part damped (about 3 s after the kill), then by robot 0.
    check_robot0_held_to_the_end(out, duration)
    if not re.search(r"aclm launch: sim exit 0, coordinator killed by \S+, robot 0 exit 0, robot 1 exit 0", out):
        fail("the simulator's and the robots' parts did not all exit 0")


def case_robot_sigterm(aclm):
    bus = "aclm-test-rsigterm-%d" % os.getpid()
    duration = 20.0
    la = Launch(aclm, wall_mirror_args(duration), bus)
    la.wait_for_time(2.0)
    signal_part(part_pid(bus, 1), "robot 1's part", signal.SIGTERM)
    rc, out = la.wait(timeout=120)
    print(out)
    if rc != 0:
        fail("the launch exited %d after robot 1's part was asked to stop" % rc)
    if "aclm[robot 1]: SIGTERM: the team is asked to stop" not in out:
        fail("robot 1's part did not ask for the team's stop")
    if "aclm[coordinator]: robot 1's part was asked to stop: the team stops" not in out:
        fail("the coordinator's part did not stop the team for robot 1")
    for i in range(2):
        if "robot %d: carry -> damping (operator stop)" % i not in out:
            fail("robot %d did not go carry -> damping in the team's stop sequence" % i)
    if "damping on its own" in out:
        fail("robot 1 damped on its own although the coordinator answered")
    m = re.search(r"aclm\[sim\]: ([0-9.]+) s, \d+ control periods", out)
    if m is None or float(m.group(1)) > duration - 5.0:
        fail("the run did not end early (%s s of %g)" % (m.group(1) if m else "?", duration))
    print("the run ended at %s s of %g" % (m.group(1), duration))
    if "-> fault" in out:
        fail("a robot faulted")


CASES = {"robot_sigterm": case_robot_sigterm, "mirror_coordinator_killed": case_mirror_coordinator_killed, "mirror_killed": case_mirror_killed, "mirror": case_mirror, "wall": case_wall, "telemetry": case_telemetry, "blackbox": case_blackbox, "outputs": case_outputs, "loss": case_loss, "hash": case_hash, "goal": case_goal, "killed": case_killed, "late": case_late, "sigint": case_sigint}

if __name__ == "__main__":
    if len(sys.argv) != 3 or sys.argv[2] not in CASES:
        print(__doc__)
        sys.exit(2)
    CASES[sys.argv[2]](sys.argv[1])
    print("PASS")
