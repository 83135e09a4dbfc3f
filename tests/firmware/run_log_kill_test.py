#!/usr/bin/env python3
"""A whole `aclm run --log X.csv` killed with SIGKILL keeps its CSV up to about 1 s before the kill.

docs/reliability.md, "The CSV run log": the main thread flushes the CSV on every mode change and
at least once a second of wall time (its 4 MiB stdio buffer would otherwise hold ~8 s of rows).
The run is lockstep (`--clock sim`), so its sim time runs at whatever speed the machine allows;
the progress lines it prints (and flushes) once a sim second give this script the wall time at
which a sim time was reached:

  1. start the run (60 s, default two-robot scenario), read its stdout line by line;
  2. when "t =   3.0 s" arrives (wall w3: sim time >= 3.0 s was reached before w3),
     wait KILL_AFTER_S = 1.2 s of wall time, then SIGKILL the process;
  3. the CSV must hold the row of t = 3.0 s (ROW_TOLERANCE_S = 0.004 s: two WBC cycles, the
     rows the stepper may be ahead of the log ring) — rows are flushed at most 1 s + one 20 ms
     main-loop period apart, the remaining 0.18 s is slack for a loaded machine.

In sim time the bound is 1.2 s of wall time times the run's speed (printed below, measured from
the progress lines: ~1 sim s per wall s in Release, slower under the sanitizers).

Usage: run_log_kill_test.py ACLM CONFIG_DIR WORK_DIR
"""

import os
import re
import signal
import subprocess
import sys
import threading
import time

MARK_T = 3.0            # sim s: the progress line the kill is timed from
KILL_AFTER_S = 1.2      # wall s between that line and SIGKILL
ROW_TOLERANCE_S = 0.004  # sim s: the row of MARK_T may be two 2 ms cycles short
WAIT_FOR_MARK_S = 240.0  # wall s: a sanitizer build reaches 3 s of sim time well within this

PROGRESS = re.compile(r"^\s*t =\s*([0-9.]+) s")


def fail(msg):
    print("FAIL: " + msg)
    sys.exit(1)


def last_complete_row(path):
    with open(path, "rb") as f:
        data = f.read()
    lines = data.split(b"\n")
    complete = lines[:-1]  # whatever follows the last newline is not a whole row
    if len(complete) < 1:
        return None, 0
    header = complete[0]
    if not header.startswith(b"t,"):
        fail("%s does not start with the CSV header (got %r)" % (path, header[:40]))
    rows = complete[1:]
    if not rows:
        return None, 0
    return float(rows[-1].split(b",", 1)[0]), len(rows)


def main():
    if len(sys.argv) != 4:
        print(__doc__)
        return 2
    aclm, config_dir, work = (os.path.abspath(a) for a in sys.argv[1:4])
    os.makedirs(work, exist_ok=True)
    csv = os.path.join(work, "killed.csv")
    if os.path.exists(csv):
        os.remove(csv)
    cmd = [aclm, "run", "--config-dir", config_dir, "--hal", "sim", "--clock", "sim", "--duration", "60",
           "--no-telemetry", "--no-outputs", "--log", csv]
    print("running: " + " ".join(cmd), flush=True)
    proc = subprocess.Popen(cmd, cwd=work, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, bufsize=0)

    progress = []  # (wall s, sim s) per progress line
    mark = threading.Event()
    output = []

    def reader():
        for raw in iter(proc.stdout.readline, b""):
            now = time.monotonic()
            line = raw.decode(errors="replace").rstrip("\n")
            output.append(line)
            m = PROGRESS.match(line)
            if m:
                progress.append((now, float(m.group(1))))
                if float(m.group(1)) >= MARK_T:
                    mark.set()

    t_reader = threading.Thread(target=reader, daemon=True)
    t_reader.start()
    start = time.monotonic()
    if not mark.wait(WAIT_FOR_MARK_S):
        proc.kill()
        proc.wait()
        fail("no progress line for t = %.1f s within %.0f s; output:\n%s" % (MARK_T, WAIT_FOR_MARK_S,
                                                                          "\n".join(output[-20:])))
    w_mark = next(w for (w, s) in progress if s >= MARK_T)
    time.sleep(max(0.0, w_mark + KILL_AFTER_S - time.monotonic()))
    if proc.poll() is not None:
        fail("the run ended by itself (exit %d) before the kill; output:\n%s" % (proc.returncode,
                                                                              "\n".join(output[-20:])))
    t_kill = time.monotonic()
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    t_reader.join(5)
    if proc.returncode != -signal.SIGKILL:
        fail("exit status %d, expected death by SIGKILL" % proc.returncode)

    last_t, rows = last_complete_row(csv)
    seen = [(w, s) for (w, s) in progress if w <= t_kill]
    rate = (seen[-1][1] - seen[0][1]) / (seen[-1][0] - seen[0][0]) if len(seen) >= 2 and seen[-1][0] > seen[0][0] \
        else float("nan")
    print("killed %.3f s (wall) after the start, %.3f s after the t = %.1f s line; newest progress line "
          "before the kill: t = %.1f s" % (t_kill - start, t_kill - w_mark, MARK_T, seen[-1][1]))
    print("sim speed %.2f sim s per wall s: the %.1f s wall bound is %.2f s of sim time" %
          (rate, KILL_AFTER_S, KILL_AFTER_S * rate))
    if last_t is None:
        fail("the killed run's CSV holds no complete row (the periodic flush did not happen)")
    print("CSV: %d complete rows, the last at t = %.4f s" % (rows, last_t))
    if last_t < MARK_T - ROW_TOLERANCE_S:
        fail("the last row (t = %.4f s) is older than t = %.3f s, which the run had reached %.3f s of wall "
             "time before the kill: the CSV was not flushed within 1 s" % (last_t, MARK_T, t_kill - w_mark))
    print("PASS: the CSV of a SIGKILLed run ends at t = %.4f s, at most %.1f s of wall time before the kill"
          % (last_t, KILL_AFTER_S))
    return 0


if __name__ == "__main__":
    sys.exit(main())
