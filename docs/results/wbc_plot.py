#!/usr/bin/env python3
"""Plots of the closed-loop WBC runs' `aclm run --log` CSV files (docs/wbc.md "Numbers"):
`aclm run --planner reference --motion walk --ground-truth` on one-robot-flat and
two-robots-flat-box.

  python3 docs/results/wbc_plot.py ONE_ROBOT.csv TWO_ROBOTS.csv OUTDIR
writes OUTDIR/wbc_one_robot.png and OUTDIR/wbc_two_robots.png.
"""
import csv
import sys

import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt


def load(path):
    """The numeric columns (r<i>_mode is a name)."""
    with open(path) as f:
        rows = list(csv.DictReader(f))
    return {k: [float(r[k]) for r in rows] for k in rows[0].keys() if not k.endswith("_mode")}


def one_robot(d, out):
    t = d["t"]
    fig, ax = plt.subplots(4, 1, figsize=(10, 11), sharex=True)
    ax[0].plot(t, d["r0_true_z"], label="trunk z")
    ax[0].plot(t, d["r0_true_x"], label="trunk x")
    ax[0].set_ylabel("m"); ax[0].legend(); ax[0].grid(True)
    ax[1].plot(t, d["r0_true_roll"], label="roll")
    ax[1].plot(t, d["r0_true_pitch"], label="pitch")
    ax[1].set_ylabel("rad"); ax[1].legend(); ax[1].grid(True)
    for f, name in enumerate(["LF", "RF", "LH", "RH"]):
        ax[2].plot(t, [z - 0.04 for z in d["r0_foot%d_z" % f]], label=name)
    ax[2].axhline(0.05, color="k", ls="--", lw=0.8, label="5 cm")
    ax[2].set_ylabel("foot clearance (m)"); ax[2].legend(ncol=5); ax[2].grid(True)
    ax[3].plot(t, d["r0_ref_vx"], label="commanded speed (reference CoM vx)")
    ax[3].plot(t, d["r0_true_vx"], label="trunk vx", alpha=0.6)
    ax[3].set_ylabel("m/s"); ax[3].set_xlabel("t (s)"); ax[3].legend(); ax[3].grid(True)
    fig.suptitle("aclm run --scenario one-robot-flat --planner reference --motion walk --ground-truth")
    fig.tight_layout()
    fig.savefig(out, dpi=90)


def two_robots(d, out):
    t = d["t"]
    fig, ax = plt.subplots(3, 1, figsize=(10, 9), sharex=True)
    ax[0].plot(t, d["payload_x"], label="payload x")
    ax[0].plot(t, d["r0_true_x"], label="robot 0 x")
    ax[0].plot(t, d["r1_true_x"], label="robot 1 x")
    ax[0].plot(t, d["payload_z"], label="payload z")
    ax[0].set_ylabel("m"); ax[0].legend(); ax[0].grid(True)
    for i in range(2):
        ax[1].plot(t, d["r%d_f_plan_z" % i], label="robot %d planned f_z" % i)
        ax[1].plot(t, d["r%d_f_act_z" % i], label="robot %d achieved f_z (weld)" % i, alpha=0.6)
    ax[1].set_ylabel("handle force on robot, z (N)"); ax[1].legend(); ax[1].grid(True)
    for i in range(2):
        ax[2].plot(t, d["r%d_hand_err" % i], label="robot %d hand error" % i)
    ax[2].set_ylabel("m"); ax[2].set_xlabel("t (s)"); ax[2].legend(); ax[2].grid(True)
    fig.suptitle("aclm run --scenario two-robots-flat-box --planner reference --motion walk --ground-truth (carry 5 m)")
    fig.tight_layout()
    fig.savefig(out, dpi=90)


def main():
    if len(sys.argv) != 4:
        print(__doc__)
        return 2
    one_robot(load(sys.argv[1]), sys.argv[3] + "/wbc_one_robot.png")
    two_robots(load(sys.argv[2]), sys.argv[3] + "/wbc_two_robots.png")
    return 0


if __name__ == "__main__":
    sys.exit(main())
