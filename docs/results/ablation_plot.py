#!/usr/bin/env python3
"""Plot `aclm experiment ablation`: per handle-wrench mode and seed over time, the payload's
tilt in MuJoCo (sqrt(roll^2 + pitch^2); its reference is level, so this is the angular error
against the task), its rotation error against the plan (the angle of the whole rotation
between planned and simulated orientation) and its position error against the plan.

    python3 docs/results/ablation_plot.py OUT.png TITLE "LABEL=SERIES.csv=LOG.csv" ...

(the series CSV of `aclm experiment ablation`: t, track_pos_m, track_ang_deg, ...; the run's
CSV log: t, payload_roll, payload_pitch, ...).
`aclm experiment ablation --plot OUT.png` runs it from tools/ next to the binary.
"""
import csv
import math
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

COLOURS = {"full": "tab:blue", "force": "tab:red", "torque_x": "tab:green"}


def read(path, every=10):
    t, pos, ang = [], [], []
    with open(path) as f:
        for k, row in enumerate(csv.DictReader(f)):
            if k % every:
                continue
            a = float(row["track_ang_deg"]) if row["track_ang_deg"] not in ("", "nan") else math.nan
            p = float(row["track_pos_m"]) if row["track_pos_m"] not in ("", "nan") else math.nan
            t.append(float(row["t"]))
            ang.append(a)
            pos.append(p)
    return t, pos, ang


def read_tilt(path, every=10):
    t, tilt = [], []
    with open(path) as f:
        for k, row in enumerate(csv.DictReader(f)):
            if k % every:
                continue
            t.append(float(row["t"]))
            tilt.append(math.degrees(math.hypot(float(row["payload_roll"]), float(row["payload_pitch"]))))
    return t, tilt


def main():
    if len(sys.argv) < 4:
        sys.exit(__doc__)
    out, title = sys.argv[1], sys.argv[2]
    fig, (ax_t, ax_a, ax_p) = plt.subplots(3, 1, figsize=(10, 8.5), sharex=True)
    for arg in sys.argv[3:]:
        label, path, log = arg.split("=", 2)
        mode = label.split()[0]
        t, pos, ang = read(path)
        tt, tilt = read_tilt(log)
        ax_t.plot(tt, tilt, lw=0.9, color=COLOURS.get(mode), label=label)
        ax_a.plot(t, ang, lw=0.9, color=COLOURS.get(mode), label=label)
        ax_p.plot(t, pos, lw=0.9, color=COLOURS.get(mode), label=label)
    ax_t.set_ylabel("payload tilt (reference: level) [deg]")
    ax_a.set_ylabel("payload rotation error vs plan [deg]")
    ax_p.set_ylabel("payload position error vs plan [m]")
    ax_p.set_xlabel("run time [s]")
    for ax in (ax_t, ax_a, ax_p):
        ax.grid(alpha=0.3)
    ax_t.legend(fontsize=8)
    fig.suptitle("aclm experiment ablation: %s" % title)
    fig.tight_layout()
    fig.savefig(out, dpi=110)


if __name__ == "__main__":
    main()
