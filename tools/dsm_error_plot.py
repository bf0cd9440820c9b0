#!/usr/bin/python3
"""Plots of `volshadow dsm-error` (run by the command with /usr/bin/python3, which has the
Debian matplotlib): error against K per setting, the per-texel histograms, and the scene's own
build per setting beside the optimal floor and the alternatives at the same K.

usage: dsm_error_plot.py SUMMARY_JSON HISTOGRAM_CSV ERROR_VS_K_PNG HISTOGRAM_PNG VS_SETTING_PNG
The PNG paths may be temporary names: the format is given explicitly, not by extension.
"""
import csv
import json
import math
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

# Zero errors have no place on a log axis; they are drawn at this value (the float floor of
# alpha in [0, 1] is about 6e-8).
ZERO_DRAWN_AT = 1e-9
STYLE = {
    "greedy": ("C0", "o", "greedy (paper)"),
    "optimal": ("C3", "s", "optimal floor"),
    "avsm": ("C1", "^", "AVSM"),
    "opacity-slices": ("C2", "v", "opacity slices (2K)"),
}
COLUMNS_MAX = 4


def positive(values):
    return [v if v > 0 else ZERO_DRAWN_AT for v in values]


def rows_of(setting, method):
    rows = [r for r in setting["rows"] if r["method"] == method]
    return sorted(rows, key=lambda r: r["k"])


def label_of(setting):
    vary = setting["vary"]
    return ", ".join(f"{k.split('.')[-1]}={v}" for k, v in vary.items()) or setting["setting"]


def grid(n):
    cols = min(n, COLUMNS_MAX)
    return (n + cols - 1) // cols, cols


def plot_error_vs_k(settings, path):
    nrows, ncols = grid(len(settings))
    fig, axes = plt.subplots(2 * nrows, ncols, figsize=(4.2 * ncols, 6.4 * nrows), squeeze=False)
    for n, s in enumerate(settings):
        r, c = divmod(n, ncols)
        for row, (key, what) in enumerate(
            [("linf_sampled_mean", "vs sampled"), ("linf_exact_mean", "vs exact")]
        ):
            ax = axes[2 * r + row][c]
            for method, (color, marker, label) in STYLE.items():
                if method == "optimal" and key != "linf_sampled_mean":
                    continue  # the floor is a bound against the sampled function only
                rows = rows_of(s, method)
                if not rows:
                    continue
                field = "floor_texels_linf_sampled_mean" if method == "optimal" else key
                ax.plot([x["k"] for x in rows], positive([x[field] for x in rows]),
                        color=color, marker=marker, label=label)
            if key == "linf_sampled_mean":
                g = rows_of(s, "greedy")
                ax.plot([x["k"] for x in g],
                        positive([x["floor_texels_linf_sampled_mean"] for x in g]),
                        color=STYLE["greedy"][0], linestyle=":", label="greedy, floor texels")
            unc = rows_of(s, "uncompressed")
            # Against the sampled function the uncompressed map is exact by construction.
            if unc and key != "linf_sampled_mean":
                ax.axhline(max(unc[0][key], ZERO_DRAWN_AT), color="k", linestyle="--",
                           linewidth=0.8, label=f"uncompressed ({unc[0]['k']} vertices)")
            ax.set_yscale("log")
            ax.set_xlabel("K vertices a texel (2K floats)")
            ax.set_ylabel(f"mean L-inf error {what}")
            ax.set_title(label_of(s), fontsize=9)
            ax.grid(True, which="both", alpha=0.3)
            ax.legend(fontsize=7)
    for n in range(len(settings), nrows * ncols):
        r, c = divmod(n, ncols)
        axes[2 * r][c].axis("off")
        axes[2 * r + 1][c].axis("off")
    fig.tight_layout()
    fig.savefig(path, format="png", dpi=100)
    plt.close(fig)


def plot_histogram(settings, histogram_csv, path):
    bins = {}
    with open(histogram_csv, newline="") as f:
        for row in csv.DictReader(f):
            bins.setdefault((row["setting"], row["quantity"]), []).append(
                (float(row["bin_lo"]), float(row["bin_hi"]), int(row["texels"])))
    nrows, ncols = grid(len(settings))
    fig, axes = plt.subplots(nrows, ncols, figsize=(4.2 * ncols, 3.2 * nrows), squeeze=False)
    for n, s in enumerate(settings):
        ax = axes[n // ncols][n % ncols]
        for quantity, color in (("linf_sampled", "C0"), ("linf_exact", "C3")):
            rows = bins.get((s["setting"], quantity), [])
            # The bin below the first decade (0 included) is drawn one bin width left of it.
            edges = [lo if lo > 0 else hi / 10 ** 0.25 for lo, hi, _ in rows]
            if rows:
                edges.append(rows[-1][1])
                ax.stairs([t for _, _, t in rows], edges, color=color, label=quantity)
        ax.set_xscale("log")
        ax.set_xlabel("per-texel L-inf error of the own build")
        ax.set_ylabel("texels")
        ax.set_title(label_of(s), fontsize=9)
        ax.legend(fontsize=7)
    for n in range(len(settings), nrows * ncols):
        axes[n // ncols][n % ncols].axis("off")
    fig.tight_layout()
    fig.savefig(path, format="png", dpi=100)
    plt.close(fig)


def plot_vs_setting(settings, path):
    fig, ax = plt.subplots(figsize=(max(5.0, 0.8 * len(settings) + 2), 3.6))
    xs = list(range(len(settings)))
    own = [s["own"]["linf_sampled_mean"] for s in settings]
    ax.plot(xs, positive(own), color="C0", marker="o", label="own build (mean L-inf vs sampled)")
    for method in ("optimal", "avsm", "opacity-slices"):
        color, marker, label = STYLE[method]
        ys = []
        for s in settings:
            at = [r for r in rows_of(s, method) if r["k"] == s["own"]["k"]]
            field = "floor_texels_linf_sampled_mean" if method == "optimal" else "linf_sampled_mean"
            ys.append(at[0][field] if at else math.nan)
        ax.plot(xs, positive(ys), color=color, marker=marker, linestyle="--",
                label=f"{label} at the own K")
    ax.set_xticks(xs)
    ax.set_xticklabels([label_of(s) for s in settings], rotation=30, ha="right", fontsize=8)
    ax.set_yscale("log")
    ax.set_ylabel("mean L-inf error vs sampled")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, format="png", dpi=100)
    plt.close(fig)


def main(argv):
    if len(argv) != 6:
        sys.exit(__doc__)
    with open(argv[1]) as f:
        settings = json.load(f)["settings"]
    plot_error_vs_k(settings, argv[3])
    plot_histogram(settings, argv[2], argv[4])
    plot_vs_setting(settings, argv[5])


if __name__ == "__main__":
    main(sys.argv)
