#!/usr/bin/python3
"""Draws a sweep's Pareto plot: colour RMSE against ms per frame (data rebuilt every frame),
log-log, one series per technique (and per classification where the sweep has both: the
pre-integrated points as triangles), the front as a step line.

Usage: plot_pareto.py sweep.csv pareto.png [title]   (run with /usr/bin/python3: Debian's
python3-matplotlib; `volshadow sweep` calls it at the merge)."""
import csv
import sys

import matplotlib

matplotlib.use("Agg")  # no display: write the file only
import matplotlib.pyplot as plt  # noqa: E402

ERROR, TIME = "colour_rmse", "ms_total"
CLASSIFICATION = "transfer_function.preintegrated"  # a sweep key: "true" or "false"


def series(rows):
    """(label, marker, rows) per technique, split by classification where both occur."""
    both = len({r.get(CLASSIFICATION, "") for r in rows}) > 1
    out = []
    for technique in dict.fromkeys(r["technique"] for r in rows):
        mine = [r for r in rows if r["technique"] == technique]
        if not both:
            out.append((technique, "o", mine))
            continue
        for value, name, marker in (("false", "post-classified", "o"),
                                    ("true", "pre-integrated", "^")):
            part = [r for r in mine if r.get(CLASSIFICATION) == value]
            if part:
                out.append((f"{technique}, {name}", marker, part))
    return out


def main(argv):
    if len(argv) < 3:
        sys.stderr.write(__doc__)
        return 2
    with open(argv[1], newline="") as f:
        rows = list(csv.DictReader(f))
    if not rows:
        sys.stderr.write("plot_pareto.py: %s has no rows\n" % argv[1])
        return 1
    errors = [float(r[ERROR]) for r in rows]
    positive = [e for e in errors if e > 0]
    # A log axis cannot show 0: an exact match sits a decade under the least error drawn.
    floor = min(positive) / 10 if positive else 1e-12
    fig, ax = plt.subplots(figsize=(7.5, 5.0), dpi=120)
    for label, marker, part in series(rows):
        pts = [(float(r[TIME]), max(float(r[ERROR]), floor)) for r in part]
        ax.scatter([p[0] for p in pts], [p[1] for p in pts], label=label, marker=marker, s=22)
    front = sorted((float(r[TIME]), max(float(r[ERROR]), floor)) for r in rows
                   if r["pareto"] == "1")
    if front:
        ax.step([p[0] for p in front], [p[1] for p in front], where="post", color="black",
                linewidth=1.0, label="Pareto front")
        ax.scatter([p[0] for p in front], [p[1] for p in front], facecolors="none",
                   edgecolors="black", s=70, linewidths=1.0)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("ms per frame, shadow data rebuilt every frame (median)")
    ax.set_ylabel("colour RMSE against the exact reference")
    ax.set_title(argv[3] if len(argv) > 3 else "sweep")
    ax.grid(True, which="both", linewidth=0.3, alpha=0.5)
    ax.legend(fontsize=7, loc="best")
    fig.tight_layout()
    fig.savefig(argv[2], format="png")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
