#!/usr/bin/env python3
"""Plot one run of `aclm experiment obstacles`: a top view of the course (the obstacle
cylinders, the payload's and the robots' paths, the straight reference), the smallest
clearance of the robots and of the payload to any obstacle over time (MuJoCo geometry), and
the payload's tracking error against its plan (position; orientation: the angle of the whole
rotation) with the paper's maxima. The robots' paths are their trunk origins.

    python3 docs/results/obstacles_plot.py OUT.png TITLE LOG.csv SERIES.csv CLEARANCE.csv \
        "x,y,r;x,y,r;..." "x0,y0;x1,y1;..."

(the obstacle cylinders, then the reference's start and waypoints).

`aclm experiment obstacles` runs it from tools/ next to the binary for every run.
"""
import csv
import math
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.patches import Circle  # noqa: E402

PAPER_POS_M = 0.018
PAPER_ANG_DEG = 1.64


def columns(path, names, every=1):
    out = {k: [] for k in names}
    with open(path, encoding="utf-8") as f:
        for i, r in enumerate(csv.DictReader(f)):
            if i % every:
                continue
            for k in names:
                v = r.get(k, "")
                try:
                    out[k].append(float(v))
                except (TypeError, ValueError):
                    out[k].append(math.nan)
    return out


def main(argv):
    if len(argv) != 8:
        sys.stderr.write(__doc__)
        return 2
    png, title, log, series, clearance, obstacles, reference = argv[1:]
    with open(log, encoding="utf-8") as f:
        header = next(csv.reader(f))
    robots = sorted({int(c[1:c.index("_")]) for c in header if c.startswith("r") and c.endswith("_true_x")})
    names = ["t", "payload_x", "payload_y", "payload_plan_x", "payload_plan_y"]
    for i in robots:
        names += [f"r{i}_true_x", f"r{i}_true_y"]
    lg = columns(log, names, every=10)
    se = columns(series, ["t", "track_pos_m", "track_ang_deg"])
    cl = columns(clearance, ["t", "clearance_robots_m", "clearance_payload_m"], every=5)

    fig = plt.figure(figsize=(13, 7))
    top = fig.add_subplot(1, 2, 1)
    for o in filter(None, obstacles.split(";")):
        x, y, r = (float(v) for v in o.split(","))
        top.add_patch(Circle((x, y), r, color="0.6", alpha=0.7))
    ref = [tuple(float(v) for v in p.split(",")) for p in filter(None, reference.split(";"))]
    top.plot([p[0] for p in ref], [p[1] for p in ref], "k:", lw=1, label="reference (payload)")
    top.plot(lg["payload_plan_x"], lg["payload_plan_y"], color="tab:green", lw=1, alpha=0.7, label="payload plan")
    top.plot(lg["payload_x"], lg["payload_y"], color="tab:blue", lw=2, label="payload")
    for i in robots:
        top.plot(lg[f"r{i}_true_x"], lg[f"r{i}_true_y"], lw=1, label=f"robot {i} trunk")
    top.set_aspect("equal")
    top.set_xlabel("x [m]")
    top.set_ylabel("y [m]")
    top.set_title("top view")
    top.legend(loc="lower right", fontsize=8)

    c = fig.add_subplot(3, 2, 2)
    c.plot(cl["t"], cl["clearance_robots_m"], label="robots (min)")
    c.plot(cl["t"], cl["clearance_payload_m"], label="payload")
    c.axhline(0.0, color="r", lw=1)
    c.set_ylabel("clearance [m]")
    c.set_ylim(bottom=min(-0.05, min([v for v in cl["clearance_robots_m"] if math.isfinite(v)] or [0.0])),
               top=1.5)
    c.legend(fontsize=8)
    c.set_title(title)

    p = fig.add_subplot(3, 2, 4, sharex=c)
    p.plot(se["t"], se["track_pos_m"], lw=0.8)
    p.axhline(PAPER_POS_M, color="r", ls="--", lw=1, label=f"paper max {PAPER_POS_M} m")
    p.set_ylabel("payload pos err [m]")
    p.legend(fontsize=8)

    a = fig.add_subplot(3, 2, 6, sharex=c)
    a.plot(se["t"], se["track_ang_deg"], lw=0.8)
    a.axhline(PAPER_ANG_DEG, color="r", ls="--", lw=1, label=f"paper max {PAPER_ANG_DEG}°")
    a.set_ylabel("payload orient. err [deg]")
    a.set_xlabel("t [s]")
    a.legend(fontsize=8)

    fig.tight_layout()
    fig.savefig(png, dpi=110)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
