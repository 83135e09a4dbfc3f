#!/usr/bin/env python3
"""Plots a trace written by the estimation sim tests (ACLM_ESTIMATION_CSV_DIR=<dir>):
estimated vs true trunk position and forward velocity, and estimated vs true contact of one
foot. Usage: estimation_plot.py <estimation_wbc_trot.csv> <out.png>"""
import csv
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt


def main():
    rows = list(csv.DictReader(open(sys.argv[1])))
    col = lambda k: [float(r[k]) for r in rows]
    t = col("t")
    fig, ax = plt.subplots(4, 1, figsize=(10, 10), sharex=True)
    ax[0].plot(t, col("x"), label="x true")
    ax[0].plot(t, col("xe"), "--", label="x estimate")
    ax[0].set_ylabel("m")
    ax[0].legend(loc="upper left")
    ax[1].plot(t, col("z"), label="z true")
    ax[1].plot(t, col("ze"), "--", label="z estimate")
    ax[1].set_ylabel("m")
    ax[1].legend(loc="upper left")
    ax[2].plot(t, col("vx"), label="v_x true", linewidth=0.8)
    ax[2].plot(t, col("vxe"), label="v_x estimate", linewidth=0.8)
    ax[2].set_ylabel("m/s")
    ax[2].legend(loc="upper left")
    ax[3].plot(t, [c + 0.05 for c in col("c0")], label="LF contact (simulator)")
    ax[3].plot(t, col("ce0"), label="LF contact (estimated)")
    ax[3].plot(t, [c - 0.05 for c in col("plan0")], ":", label="LF planned stance")
    ax[3].set_ylabel("contact")
    ax[3].set_xlabel("t (s)")
    ax[3].legend(loc="upper left")
    fig.suptitle("State estimation on the WBC trot (sim HAL, sensor noise on)")
    fig.tight_layout()
    fig.savefig(sys.argv[2], dpi=90)


if __name__ == "__main__":
    main()
