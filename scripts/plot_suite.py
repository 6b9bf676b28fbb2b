#!/usr/bin/python3
"""The suite's own plot (run by `mhslam suite`, or by hand after `mhslam suite --merge`).

    /usr/bin/python3 scripts/plot_suite.py DIR/summary.json -o DIR/plots

Writes rmse_by_sequence.png: the SE(3) ATE RMSE of every variant per sequence (mean over
the seeds, the spread over seeds as error bars), the paper's Table II as bars.
Uses Debian's numpy and matplotlib (/usr/bin/python3), headless.
"""
import argparse
import json
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("summary", help="summary.json of mhslam suite")
    ap.add_argument("-o", "--output", required=True, help="folder for the PNG")
    a = ap.parse_args()
    try:
        with open(a.summary) as f:
            summary = json.load(f)
        cells = summary["cells"]
    except (OSError, ValueError, KeyError) as e:
        sys.exit(f"{a.summary}: not a summary.json of mhslam suite ({e})")
    scenes, variants = [], []
    for c in cells:
        if c["scene"] not in scenes:
            scenes.append(c["scene"])
        if c["variant"] not in variants:
            variants.append(c["variant"])
    if not scenes:
        sys.exit(f"{a.summary}: no runs")
    mean = np.full((len(scenes), len(variants)), np.nan)
    std = np.zeros_like(mean)
    for c in cells:
        f = c["figures"].get("ate_rmse_m")
        if f is not None:
            i, j = scenes.index(c["scene"]), variants.index(c["variant"])
            mean[i, j], std[i, j] = f["mean"], f["std"]
    os.makedirs(a.output, exist_ok=True)
    fig, ax = plt.subplots(figsize=(min(12.0, 2.5 + 1.1 * len(scenes)), 3.8))
    width = 0.8 / len(variants)
    x = np.arange(len(scenes))
    for j, v in enumerate(variants):
        ok = np.isfinite(mean[:, j])  # a variant not run on a scene gets no bar
        ax.bar(x[ok] + (j - (len(variants) - 1) / 2) * width, mean[ok, j], width, yerr=std[ok, j], label=v, capsize=2)
    finite = mean[np.isfinite(mean) & (mean > 0)]
    if finite.size and finite.max() / finite.min() > 20:  # errors of centimetres and metres side by side
        ax.set_yscale("log")
    ax.set_xticks(x)
    ax.set_xticklabels(scenes)
    ax.set_ylabel("ATE RMSE (m, SE(3))")
    ax.set_title(f"mhslam suite {summary.get('profile', {}).get('name', '')}: ATE RMSE per sequence")
    ax.legend(fontsize=8)
    ax.grid(axis="y", alpha=0.3)
    fig.tight_layout()
    path = os.path.join(a.output, "rmse_by_sequence.png")
    fig.savefig(path, dpi=110)
    print(f"plots: {path}")


if __name__ == "__main__":
    main()
