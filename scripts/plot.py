#!/usr/bin/python3
"""Plots of evaluated mhslam runs (run `mhslam eval SEQ OUT` first).

    /usr/bin/python3 scripts/plot.py SEQ RUN [RUN ...] -o DIR

Writes into DIR:
  ate_over_time.png  ATE (SE(3)-aligned position error) of every run over time, as the
                     paper's Fig. 6 shows baseline against semantic;
  top_down.png       the ground truth and each run's aligned trajectory seen from above,
                     the runs coloured by their error;
  rmse.png           ATE RMSE per run (mode) as bars.
Reads SEQ/groundtruth.txt and, per RUN, metrics.json and trajectory_aligned.txt.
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


def load_tum(path):
    rows = []
    with open(path) as f:
        for number, line in enumerate(f, 1):
            line = line.strip()
            if not line or line.startswith("#"):
                continue
            values = line.replace(",", " ").split()
            if len(values) != 8:
                sys.exit(f"{path}:{number}: expected 8 values (t x y z qx qy qz qw), got {len(values)}")
            rows.append([float(v) for v in values])
    if not rows:
        sys.exit(f"{path}: no poses")
    return np.array(rows)


def errors_against(gt, est, max_dt=0.02):
    """Position error of each estimated pose against the ground-truth pose nearest in time."""
    idx = np.clip(np.searchsorted(gt[:, 0], est[:, 0]), 1, len(gt) - 1)
    left = gt[idx - 1, 0]
    right = gt[idx, 0]
    idx = np.where(np.abs(est[:, 0] - left) < np.abs(est[:, 0] - right), idx - 1, idx)
    ok = np.abs(gt[idx, 0] - est[:, 0]) <= max_dt
    return est[ok], np.linalg.norm(est[ok, 1:4] - gt[idx[ok], 1:4], axis=1)


def label_of(metrics, run):
    mode, folder = metrics.get("mode", "?"), os.path.basename(os.path.normpath(run))
    return mode if folder == mode else f"{mode} ({folder})"


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("seq", help="sequence folder (groundtruth.txt)")
    ap.add_argument("runs", nargs="+", help="run folders, evaluated (metrics.json, trajectory_aligned.txt)")
    ap.add_argument("-o", "--output", required=True, help="folder for the PNGs")
    ap.add_argument("--title", help="the sequence's name in the titles (default: SEQ's folder name)")
    ap.add_argument("--dpi", type=int, default=110,
                    help="pixels per inch: ate_over_time.png is 8 x 3.5 inches, top_down.png 5 x 4.5 per run")
    a = ap.parse_args()
    if not 20 <= a.dpi <= 600:
        sys.exit(f"--dpi {a.dpi}: expected 20..600")

    gt = load_tum(os.path.join(a.seq, "groundtruth.txt"))
    runs = []
    for r in a.runs:
        mpath = os.path.join(r, "metrics.json")
        tpath = os.path.join(r, "trajectory_aligned.txt")
        for p in (mpath, tpath):
            if not os.path.isfile(p):
                sys.exit(f"{p}: missing; run `mhslam eval {a.seq} {r}` first")
        with open(mpath) as f:
            metrics = json.load(f)
        est, err = errors_against(gt, load_tum(tpath))
        runs.append((label_of(metrics, r), metrics, est, err))
    os.makedirs(a.output, exist_ok=True)
    t0 = gt[0, 0]
    name = a.title or os.path.basename(os.path.normpath(a.seq))

    fig, ax = plt.subplots(figsize=(8, 3.5))
    for label, _, est, err in runs:
        ax.plot(est[:, 0] - t0, err, ".", markersize=2, label=f"{label}: RMSE {np.sqrt(np.mean(err ** 2)):.3f} m")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("ATE (m)")
    ax.set_title(f"{name}: position error over time (SE(3) aligned)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(os.path.join(a.output, "ate_over_time.png"), dpi=a.dpi)
    plt.close(fig)

    fig, axes = plt.subplots(1, len(runs), figsize=(5 * len(runs), 4.5), squeeze=False)
    vmax = max(float(err.max()) for *_, err in runs) if runs else 1.0
    for ax, (label, _, est, err) in zip(axes[0], runs):
        ax.plot(gt[:, 1], gt[:, 2], "-", color="0.6", linewidth=1, label="ground truth")
        sc = ax.scatter(est[:, 1], est[:, 2], c=err, s=3, cmap="viridis", vmin=0.0, vmax=vmax)
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_title(label, fontsize=9)
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.legend(fontsize=7, loc="best")
        fig.colorbar(sc, ax=ax, label="ATE (m)")
    fig.suptitle(f"{name}: top view")
    fig.tight_layout()
    fig.savefig(os.path.join(a.output, "top_down.png"), dpi=a.dpi)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(max(3.0, 1.2 * len(runs) + 1.5), 3.2))
    labels = [label for label, *_ in runs]
    rmse = [(m.get("ate", {}).get("se3") or {}).get("rmse", np.nan) for _, m, *_ in runs]
    std = [(m.get("ate", {}).get("se3") or {}).get("std", np.nan) for _, m, *_ in runs]
    ax.bar(range(len(runs)), rmse, yerr=std, color=["tab:blue", "tab:orange", "tab:green", "tab:red"][: len(runs)])
    ax.set_xticks(range(len(runs)), labels, rotation=20, fontsize=8, ha="right")
    ax.set_ylabel("ATE RMSE (m)")
    ax.set_title(name)
    fig.tight_layout()
    fig.savefig(os.path.join(a.output, "rmse.png"), dpi=a.dpi)
    plt.close(fig)
    print(f"plots: {', '.join(os.path.join(a.output, p) for p in ('ate_over_time.png', 'top_down.png', 'rmse.png'))}")


if __name__ == "__main__":
    main()
