#!/usr/bin/env python3
"""Plot a black-box dump from the CSVs `aclm blackbox FILE --csv PREFIX` writes: per robot the
estimated base height, the mode and the fault cycles, the commanded torque; per MPC solve the
residual and the solve time. The trigger time is a vertical line. `aclm blackbox FILE --plot
OUT.png` runs this script itself.

    python3 docs/results/blackbox_plot.py PREFIX.wbc.csv PREFIX.mpc.csv OUT.png
"""
import csv
import math
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

MODES = ["boot", "passive", "damping", "stand-up", "ready", "carry", "fault"]


def read(path):
    meta = {}
    with open(path, encoding="utf-8") as f:
        first = f.readline()
        if first.startswith("#"):
            for item in first[1:].split():
                if "=" in item:
                    k, v = item.split("=", 1)
                    meta[k] = v
        else:
            f.seek(0)
        return meta, list(csv.DictReader(f))


def main() -> int:
    if len(sys.argv) != 4:
        print(__doc__)
        return 2
    meta, wbc = read(sys.argv[1])
    _, mpc = read(sys.argv[2])
    if not wbc and not mpc:
        print("empty black box", sys.argv[1])
        return 1
    robots = sorted({int(r["robot"]) for r in wbc})
    fig, ax = plt.subplots(5, 1, figsize=(9, 12), sharex=True)
    for i in robots:
        rows = [r for r in wbc if int(r["robot"]) == i]
        t = [float(r["t"]) for r in rows]
        ax[0].plot(t, [float(r["est_z"]) for r in rows], label=f"robot {i}")
        ax[1].plot(t, [MODES.index(r["mode"]) if r["mode"] in MODES else -1 for r in rows], label=f"robot {i}")
        ft = [float(r["t"]) for r in rows if int(r["faults"]) != 0]
        ax[1].plot(ft, [6.4 + 0.1 * i] * len(ft), "x", markersize=3, label=f"robot {i} fault bits")
        tau = [math.sqrt(sum(float(r[f"cmd_tau{j}"]) ** 2 for j in range(19))) for r in rows]
        ax[2].plot(t, tau, label=f"robot {i}")
    ax[0].set_ylabel("estimated base z (m)")
    ax[1].set_yticks(range(len(MODES)))
    ax[1].set_yticklabels(MODES)
    ax[1].set_ylabel("mode")
    ax[2].set_ylabel("|commanded tau_ff| (N m)")
    if mpc:
        t = [float(r["t"]) for r in mpc]
        ax[3].semilogy(t, [max(float(r["residual"]), 1e-9) if r["residual"] != "nan" else float("nan") for r in mpc])
        ax[4].plot(t, [float(r["solve_ms"]) for r in mpc], label="solve")
        bad = [float(r["t"]) for r in mpc if int(r["outcome"]) != 0]
        ax[4].plot(bad, [0.0] * len(bad), "rx", label="not publishable")
    ax[3].set_ylabel("ADMM residual")
    ax[4].set_ylabel("MPC solve (ms CPU)")
    ax[4].set_xlabel("run time (s)")
    trig = float(meta.get("trigger_t", "-1"))
    for a in ax:
        if trig >= 0:
            a.axvline(trig, color="r", linestyle="--", linewidth=0.8)
        a.grid(True, alpha=0.3)
        if a.get_legend_handles_labels()[0]:
            a.legend(fontsize=7, loc="best")
    fig.suptitle(f"black box: reason {meta.get('reason', '?')}, robot {meta.get('robot', '?')}")
    fig.tight_layout()
    fig.savefig(sys.argv[3], dpi=100)
    return 0


if __name__ == "__main__":
    sys.exit(main())
