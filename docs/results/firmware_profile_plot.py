#!/usr/bin/env python3
"""Plot `aclm profile --json` output: per loop and stage, p50 / p99 / p99.9 / max (log scale),
with each loop's period as a reference line.

    python3 docs/results/firmware_profile_plot.py profile.json docs/results/firmware_profile_sim.png
"""
import json
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def main() -> int:
    if len(sys.argv) != 3:
        print(__doc__)
        return 2
    with open(sys.argv[1], encoding="utf-8") as f:
        report = json.load(f)
    results = [r for r in report["results"] if r.get("n", 0) > 0]
    if not results:
        print("no results with samples in", sys.argv[1])
        return 1
    labels = [r["name"].removeprefix("profile.") for r in results]
    keys = [("median", "p50"), ("p99", "p99"), ("p999", "p99.9"), ("max", "max")]
    fig, ax = plt.subplots(figsize=(max(8, 0.55 * len(results) + 3), 5.5))
    width = 0.2
    for j, (key, name) in enumerate(keys):
        xs = [i + (j - 1.5) * width for i in range(len(results))]
        ax.bar(xs, [max(r.get(key, 0.0), 0.1) for r in results], width, label=name)
    periods = {}
    for r in results:
        loop = r.get("loop") or r["name"].split(".")[1]
        p = r.get("period_us")
        if p:
            periods[loop] = p
    for loop, p in periods.items():
        ax.axhline(p, linestyle="--", linewidth=0.8, color="grey")
        ax.text(len(results) - 0.5, p * 1.05, f"{loop} period {p / 1000:.0f} ms", fontsize=7,
                ha="right", color="grey")
    ax.set_yscale("log")
    ax.set_ylabel("µs")
    ax.set_xticks(range(len(results)))
    ax.set_xticklabels(labels, rotation=60, ha="right", fontsize=8)
    meta = report.get("meta", {})
    ax.set_title(
        f"aclm profile — {meta.get('hal', '?')} HAL, {meta.get('robots', '?')} robots, "
        f"load {meta.get('load', '?')}, {meta.get('rt', '?')}, {meta.get('cpu_model', meta.get('cpu', ''))}",
        fontsize=9)
    ax.legend(fontsize=8)
    ax.grid(axis="y", which="both", alpha=0.3)
    fig.tight_layout()
    fig.savefig(sys.argv[2], dpi=110)
    print("wrote", sys.argv[2])
    return 0


if __name__ == "__main__":
    sys.exit(main())
