#!/usr/bin/env python3
"""Box plots of `aclm experiment robustness`: the payload's position and rotation tracking
error against its plan per relative model error, one panel row per kind of error (mass,
inertia), one box colour per true payload mass, drawn from the statistics in the JSON (median,
quartiles, 1.5-IQR whiskers over every control period of every trial; outliers not drawn).
A cell with a failed trial is marked with its success count above its box.

    python3 docs/results/robustness_plot.py OUT.png ROBUSTNESS.json

`aclm experiment robustness --json FILE --plot OUT.png` runs it from tools/ next to the binary.
"""
import json
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

PAPER_FAILURE = 0.67


def main():
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    out, path = sys.argv[1], sys.argv[2]
    with open(path) as f:
        doc = json.load(f)
    rows = [r for r in doc["results"] if r["name"].startswith("robustness.payload_track")]
    kinds = [k for k in ("mass", "inertia") if any(r["error_kind"] == k for r in rows)]
    masses = sorted({r["mass_kg"] for r in rows})
    errors = sorted({r["error"] for r in rows})
    colours = plt.cm.viridis([0.15 + 0.7 * i / max(1, len(masses) - 1) for i in range(len(masses))])
    width = 0.8 / len(masses)
    fig, axes = plt.subplots(len(kinds), 2, figsize=(11, 3.6 * len(kinds)), squeeze=False)
    for r_i, kind in enumerate(kinds):
        for c_i, (metric, unit, label) in enumerate(
            [("robustness.payload_track_pos", "m", "position error"),
             ("robustness.payload_track_ang", "deg", "rotation error")]
        ):
            ax = axes[r_i][c_i]
            top = 0.0
            for m_i, mass in enumerate(masses):
                stats, where, marks = [], [], []
                for e_i, err in enumerate(errors):
                    cell = [r for r in rows if r["name"] == metric and r["error_kind"] == kind
                            and r["mass_kg"] == mass and r["error"] == err]
                    if not cell or not cell[0]["n"]:
                        continue
                    c = cell[0]
                    stats.append({"med": c["median"], "q1": c["q1"], "q3": c["q3"],
                                  "whislo": c["whisker_lo"], "whishi": c["whisker_hi"], "fliers": []})
                    x = e_i + (m_i - (len(masses) - 1) / 2) * width
                    where.append(x)
                    top = max(top, c["whisker_hi"])
                    if c["successes"] < c["trials"]:
                        marks.append((x, c["whisker_hi"], "%d/%d" % (c["successes"], c["trials"])))
                if not stats:
                    continue
                bp = ax.bxp(stats, positions=where, widths=width * 0.85, patch_artist=True, showfliers=False)
                for patch in bp["boxes"]:
                    patch.set_facecolor(colours[m_i])
                    patch.set_alpha(0.8)
                for med in bp["medians"]:
                    med.set_color("black")
                ax.plot([], [], "s", color=colours[m_i], label="%g kg" % mass)
                for x, y, text in marks:
                    ax.annotate(text, (x, y), textcoords="offset points", xytext=(0, 3), ha="center",
                                fontsize=7, color="red")
            ax.set_xticks(range(len(errors)))
            ax.set_xticklabels(["%+.0f %%" % (100 * e) for e in errors])
            ax.set_xlim(-0.6, len(errors) - 0.4)
            ax.set_ylim(0, top * 1.15 if top > 0 else 1)
            ax.set_xlabel("%s model error (modelled = true x (1 + e)); red: successes / trials" % kind)
            ax.set_ylabel("payload %s [%s]" % (label, unit))
            ax.grid(axis="y", alpha=0.3)
            if r_i == 0 and c_i == 0:
                ax.legend(title="true mass", fontsize=8)
    identified = any(r.get("identify_payload") == "on" for r in rows)
    fig.suptitle("aclm experiment robustness: %s%s (paper: failure near %d %% error)"
                 % (doc["meta"].get("scenario", ""), ", payload identified online" if identified else "",
                    round(100 * PAPER_FAILURE)))
    fig.tight_layout()
    fig.savefig(out, dpi=110)


if __name__ == "__main__":
    main()
