#!/usr/bin/env python3
"""Plot an `aclm run --log FILE.csv` run: payload actual vs planned, per-robot base and
hand tracking errors, estimate error against the simulator, and the state-machine mode.

    python3 docs/results/firmware_run_plot.py run.csv docs/results/firmware_run_team_default_plot.png
"""
import csv
import math
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

MODES = ["boot", "passive", "damping", "stand-up", "ready", "carry", "fault"]


def main() -> int:
    if len(sys.argv) != 3:
        print(__doc__)
        return 2
    with open(sys.argv[1], encoding="utf-8") as f:
        rows = list(csv.DictReader(f))
    if not rows:
        print("empty log", sys.argv[1])
        return 1
    t = [float(r["t"]) for r in rows]
    robots = sorted({int(k[1:k.index("_")]) for k in rows[0] if k.startswith("r") and k[1].isdigit()})
    fig, ax = plt.subplots(4, 1, figsize=(9, 10), sharex=True)
    if "payload_x" in rows[0]:
        ax[0].plot(t, [float(r["payload_x"]) for r in rows], label="payload x (actual)")
        ax[0].plot(t, [float(r["payload_plan_x"]) for r in rows], "--", label="payload x (planned)")
        ax[0].plot(t, [float(r["payload_z"]) for r in rows], label="payload z (actual)")
    ax[0].set_ylabel("m")
    ax[0].legend(fontsize=8)
    for i in robots:
        ax[1].plot(t, [float(r[f"r{i}_base_err"]) for r in rows], label=f"robot {i} base")
        ax[1].plot(t, [float(r[f"r{i}_hand_err"]) for r in rows], label=f"robot {i} hand")
        est = []
        for r in rows:
            dx = float(r[f"r{i}_est_x"]) - float(r[f"r{i}_true_x"])
            dy = float(r[f"r{i}_est_y"]) - float(r[f"r{i}_true_y"])
            dz = float(r[f"r{i}_est_z"]) - float(r[f"r{i}_true_z"])
            est.append(math.sqrt(dx * dx + dy * dy + dz * dz))
        ax[2].plot(t, est, label=f"robot {i} |p_est − p_true|")
        ax[3].plot(t, [MODES.index(r[f"r{i}_mode"]) for r in rows], label=f"robot {i}")
    ax[1].set_ylabel("tracking error, m")
    ax[1].legend(fontsize=8)
    ax[2].set_ylabel("estimate error, m")
    ax[2].legend(fontsize=8)
    ax[3].set_yticks(range(len(MODES)))
    ax[3].set_yticklabels(MODES, fontsize=8)
    ax[3].set_xlabel("t, s")
    ax[3].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(sys.argv[2], dpi=100)
    print("wrote", sys.argv[2])
    return 0


if __name__ == "__main__":
    sys.exit(main())
