#!/usr/bin/env python3
"""Plot one scenario of `aclm experiment terrains`: payload tracking error against the plan
(position, yaw) and the smallest joint-limit margin over time, one line per seed, from the
per-run series CSVs the command writes (<scenario>-seed<k>-series.csv).

    python3 docs/results/terrains_plot.py OUT.png TITLE SERIES.csv [SERIES.csv ...]

`aclm experiment terrains` runs it from tools/ next to the binary for every scenario.
"""
import csv
import math
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

FAULT_MARGIN = -0.1  # rad: the safety machine faults this far past a joint's range


def read(path):
    with open(path, encoding="utf-8") as f:
        rows = list(csv.DictReader(f))
    cols = {k: [] for k in ("t", "track_pos_m", "track_ang_deg", "joint_margin_rad")}
    for r in rows:
        for k in cols:
            v = r.get(k, "")
            cols[k].append(float(v) if v not in ("", None) else math.nan)
    return cols


def label(path):
    stem = os.path.basename(path)
    if stem.endswith("-series.csv"):
        stem = stem[: -len("-series.csv")]
    i = stem.rfind("-seed")
    return "seed " + stem[i + 5:] if i >= 0 else stem


def main() -> int:
    if len(sys.argv) < 4:
        print(__doc__)
        return 2
    out, title, files = sys.argv[1], sys.argv[2], sys.argv[3:]
    fig, ax = plt.subplots(3, 1, figsize=(9, 8), sharex=True)
    for path in files:
        c = read(path)
        ax[0].plot(c["t"], c["track_pos_m"], label=label(path))
        ax[1].plot(c["t"], c["track_ang_deg"], label=label(path))
        ax[2].plot(c["t"], c["joint_margin_rad"], label=label(path))
    ax[0].set_ylabel("payload position\nerror vs plan, m")
    ax[1].set_ylabel("payload |yaw error|\nvs plan, deg")
    ax[2].set_ylabel("min joint-limit\nmargin, rad")
    ax[2].axhline(0.0, color="k", lw=0.8)
    ax[2].axhline(FAULT_MARGIN, color="r", lw=0.8, ls="--", label="fault threshold")
    ax[2].set_xlabel("t, s")
    for a in ax:
        a.grid(alpha=0.3)
        a.legend(fontsize=8)
    ax[0].set_title(title)
    fig.tight_layout()
    fig.savefig(out, dpi=100)
    print("wrote", out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
