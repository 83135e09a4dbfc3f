#!/usr/bin/env python3
"""Plots of the distributed-MPC study (docs/distributed-mpc.md), from the files the commands
write:

    python3 docs/results/mpc_plot.py scaling     docs/results/bench_mpc.json         docs/results/mpc_scaling.png
    python3 docs/results/mpc_plot.py convergence docs/results/bench_convergence.json docs/results/mpc_convergence.png
    python3 docs/results/mpc_plot.py topview     plan.csv                            docs/results/mpc_topview.png
"""
import csv
import json
import math
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

PAPER = {  # FACTS.md: median solve [ms] (distributed) and speed-ups over centralized
    ("flat", 2): (6.73, 3.6), ("flat", 3): (None, 7.1), ("flat", 4): (11.63, 11.4),
    ("gap-slope", 2): (18.01, 1.7), ("gap-slope", 3): (16.39, 5.0), ("gap-slope", 4): (23.03, 7.3),
}


def scaling(src, out):
    res = json.load(open(src, encoding="utf-8"))["results"]
    rows = [r for r in res if r["name"] == "mpc_solve"]
    terrains = sorted({r["terrain"] for r in rows})
    fig, axes = plt.subplots(1, len(terrains), figsize=(5.5 * len(terrains), 4.2), squeeze=False)
    for ax, terrain in zip(axes[0], terrains):
        for solver, metric, style in (("distributed", "critical_path", "o-"), ("distributed", "wall", "o--"),
                                      ("centralized", "critical_path", "s-")):
            pts = sorted((int(r["robots"]), r["median"], r["p90"]) for r in rows
                         if r["terrain"] == terrain and r["solver"] == solver
                         and r["metric"] == metric)
            if pts:
                ax.errorbar([p[0] for p in pts], [p[1] for p in pts],
                            yerr=[[0] * len(pts), [p[2] - p[1] for p in pts]], fmt=style, capsize=3,
                            label=f"{solver} ({metric.replace('_', ' ')}; median, bar to p90)")
        paper = sorted((k[1], v[0]) for k, v in PAPER.items() if k[0] == terrain and v[0])
        if paper:
            ax.plot([p[0] for p in paper], [p[1] for p in paper], "k^:", label="paper distributed median (i7-14650HX)")
        ax.set_yscale("log")
        ax.set_xlabel("robots")
        ax.set_ylabel("MPC solve [ms]")
        ax.set_title(f"{terrain}, N = 100")
        ax.set_xticks(sorted({int(r["robots"]) for r in rows}))
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out, dpi=110)


def convergence(src, out):
    res = json.load(open(src, encoding="utf-8"))["results"]
    rows = [r for r in res if r["name"] == "convergence_residual"]
    settings = []
    for r in rows:
        if r["setting"] not in settings:
            settings.append(r["setting"])
    fig, ax = plt.subplots(1, 2, figsize=(11, 4.2))
    for s in settings:
        pts = sorted((r["t"], r["median"], r["p90"]) for r in rows
                     if r["setting"] == s)
        ax[0].plot([p[0] for p in pts], [p[1] for p in pts], "-", label=f"{s} median")
        ax[0].fill_between([p[0] for p in pts], [p[1] for p in pts], [p[2] for p in pts], alpha=0.15)
    ax[0].axhline(5e-3, color="k", ls=":", label="tolerance 5e-3")
    ax[0].set_yscale("log")
    ax[0].set_xlabel("t [s]")
    ax[0].set_ylabel("consensus residual (max per 0.1 s bin)")
    ax[0].set_title("residual over time (ADMM x SQP), band to p90 over trials")
    ax[0].legend(fontsize=7)
    first = {r["setting"]: r for r in res if r["name"] == "convergence_compute_first_0.5s"}
    names = [s for s in settings if s in first]
    ax[1].bar(names, [first[s]["median"] for s in names], yerr=[[0] * len(names),
              [first[s]["p90"] - first[s]["median"] for s in names]], capsize=3)
    ax[1].set_ylabel("critical path per solve, first 0.5 s [ms]")
    ax[1].set_title("compute of the first 0.5 s (median, bar to p90)")
    fig.tight_layout()
    fig.savefig(out, dpi=110)


def topview(src, out):
    rows = list(csv.DictReader(open(src, encoding="utf-8")))
    robots = sorted({int(k[1:k.index("_")]) for k in rows[0] if k[0] == "r" and k[1].isdigit() and k.endswith("_x")})
    fig, ax = plt.subplots(figsize=(9, 4.5))
    ax.plot([float(r["p0_x"]) for r in rows], [float(r["p0_y"]) for r in rows], "k-", lw=2, label="payload CoM")
    for i in robots:
        ax.plot([float(r[f"r{i}_x"]) for r in rows], [float(r[f"r{i}_y"]) for r in rows], "-", label=f"robot {i} CoM")
        for j in range(1, 5):
            xs = [float(r[f"foot{i}{j}_x"]) for r in rows[::50] if r[f"contact{i}{j}"] == "1"]
            ys = [float(r[f"foot{i}{j}_y"]) for r in rows[::50] if r[f"contact{i}{j}"] == "1"]
            ax.plot(xs, ys, ".", ms=2, color="gray")
    step = max(1, len(rows) // 8)
    for r in rows[::step]:
        x0, y0, yaw = float(r["p0_x"]), float(r["p0_y"]), float(r["p0_yaw"])
        ax.arrow(x0, y0, 0.3 * math.cos(yaw), 0.3 * math.sin(yaw), head_width=0.05, color="k")
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title("top view (stance feet in gray)")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out, dpi=110)


def main():
    if len(sys.argv) != 4 or sys.argv[1] not in ("scaling", "convergence", "topview"):
        print(__doc__)
        return 2
    {"scaling": scaling, "convergence": convergence, "topview": topview}[sys.argv[1]](sys.argv[2], sys.argv[3])
    return 0


if __name__ == "__main__":
    sys.exit(main())
