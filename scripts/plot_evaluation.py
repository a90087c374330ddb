#!/usr/bin/python3
"""Plots of an `ilc evaluate` output folder (summary.json, pr_curves.csv, queries.csv).

Writes into OUT_DIR (default: the evaluation folder):
  pr_curves.png    precision-recall curves of every configuration (one figure)
  max_f1.png       maximum F1 per configuration, without and with verification (bars)
  timing.png       median time per stage per configuration (stacked bars, p95 of the total)
  trajectory.png   the trajectory with the loop closures accepted at the max-F1 threshold of
                   one configuration (--trajectory-config, default the best verified one):
                   true ones green, false ones red, missed loops marked by revisit category
  optimised.png    when the evaluation ran the reference backend (--odometry): ground truth,
                   odometry and the trajectory optimised with that configuration's closures

Usage: scripts/plot_evaluation.py EVAL_DIR [OUT_DIR] [--trajectory-config NAME]
"""
import argparse
import csv
import json
import os
import sys
from collections import defaultdict

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

STAGES = ["projection", "extraction", "query", "verification", "insertion"]
CATEGORIES = {
    "same_lane_same_direction": ("tab:orange", "same lane, same direction"),
    "other_lane_same_direction": ("tab:purple", "other lane, same direction"),
    "same_lane_opposite_direction": ("tab:brown", "same lane, opposite direction"),
    "other_lane_opposite_direction": ("tab:pink", "other lane, opposite direction"),
}


def label(config):
    return f"{config['name']} ({'verified' if config['verification'] else 'retrieval'})"


def read_curves(path, distance):
    curves = defaultdict(list)
    with open(path, newline="") as f:
        for r in csv.DictReader(f):
            if abs(float(r["gt_distance"]) - distance) > 1e-9:
                continue
            curves[(r["config"], r["verification"] == "on")].append(
                (float(r["recall"]), float(r["precision"])))
    return curves


def plot_pr(summary, curves, out):
    fig, ax = plt.subplots(figsize=(7, 5.5))
    names = list(dict.fromkeys(c["name"] for c in summary["configurations"]))
    colours = {n: plt.cm.tab10(i % 10) for i, n in enumerate(names)}
    for c in summary["configurations"]:
        pts = curves.get((c["name"], c["verification"]), [])
        if not pts:
            continue
        # Start at the first point's precision with zero recall, as PR curves are drawn.
        rec = [0.0] + [p[0] for p in pts]
        pre = [pts[0][1]] + [p[1] for p in pts]
        ax.plot(rec, pre, color=colours[c["name"]], linestyle="-" if c["verification"] else "--",
                label=f"{label(c)}  F1 {c['max_f1']:.2f}")
    ax.set_xlabel("recall")
    ax.set_ylabel("precision")
    ax.set_xlim(0, 1.0)
    ax.set_ylim(0, 1.02)
    ax.grid(alpha=0.3)
    ax.set_title(f"Precision-recall, ground truth {summary['gt_distance_m']:g} m "
                 f"({summary['scans_evaluated']} scans)")
    ax.legend(fontsize=7, loc="lower left")
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    plt.close(fig)


def plot_f1(summary, out):
    names = list(dict.fromkeys(c["name"] for c in summary["configurations"]))
    by = {(c["name"], c["verification"]): c for c in summary["configurations"]}
    fig, ax = plt.subplots(figsize=(7, 4))
    w = 0.38
    for k, (verified, colour) in enumerate([(False, "tab:gray"), (True, "tab:blue")]):
        xs = [i + (k - 0.5) * w for i in range(len(names))]
        ys = [by[(n, verified)]["max_f1"] if (n, verified) in by else 0 for n in names]
        bars = ax.bar(xs, ys, w, color=colour,
                      label="verification on" if verified else "retrieval only (paper)")
        for b, y in zip(bars, ys):
            ax.text(b.get_x() + b.get_width() / 2, y + 0.01, f"{y:.2f}", ha="center", fontsize=7)
    ax.set_xticks(range(len(names)))
    ax.set_xticklabels(names, fontsize=8, rotation=20, ha="right")
    ax.set_ylim(0, 1.1)
    ax.set_ylabel("max F1")
    ax.legend(fontsize=8)
    ax.set_title("Maximum F1 per configuration")
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    plt.close(fig)


def plot_timing(summary, out):
    rows = summary["configurations"]
    fig, ax = plt.subplots(figsize=(8, 4.5))
    bottom = [0.0] * len(rows)
    for k, stage in enumerate(STAGES):
        ys = [r["stages"][stage]["median_ms"] for r in rows]
        ax.bar(range(len(rows)), ys, bottom=bottom, color=plt.cm.Set2(k), label=stage)
        bottom = [b + y for b, y in zip(bottom, ys)]
    p95 = [r["stages"]["total"]["p95_ms"] for r in rows]
    ax.scatter(range(len(rows)), p95, marker="_", s=200, color="k", label="p95 of the total")
    ax.set_xticks(range(len(rows)))
    ax.set_xticklabels([f"{r['name']}\n{'verified' if r['verification'] else 'retrieval'}"
                        for r in rows], fontsize=7, rotation=35, ha="right")
    ax.set_ylabel("ms per scan (median per stage)")
    ax.set_title("Time per scan by stage")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    plt.close(fig)


def finish_map(fig, ax, title, out):
    """A top view in metres with equal axes, its title and legend, written to @p out."""
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(title)
    ax.title.set_fontsize(9)
    ax.legend(fontsize=8, loc="best")
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    plt.close(fig)


def plot_trajectory(summary, queries_csv, config, out):
    by = {(c["name"], c["verification"]): c for c in summary["configurations"]}
    if config is None:
        verified = [c for c in summary["configurations"] if c["verification"]] or \
            summary["configurations"]
        best = max(verified, key=lambda c: c["max_f1"])
        key = (best["name"], best["verification"])
    else:
        name, _, mode = config.partition(":")
        key = (name, mode != "retrieval")
        if key not in by:
            sys.exit(f"plot_evaluation: no configuration {config}")
    threshold = by[key]["threshold_at_max_f1"]
    xs, ys, pos = [], [], {}
    tp, fp, missed = [], [], []
    with open(queries_csv, newline="") as f:
        for r in csv.DictReader(f):
            if r["config"] != key[0] or (r["verification"] == "on") != key[1]:
                continue
            if r["x"] == "":
                continue
            q = int(r["query"])
            pos[q] = (float(r["x"]), float(r["y"]))
            xs.append(pos[q][0])
            ys.append(pos[q][1])
            accepted = r["has_candidate"] == "1" and float(r["score"]) >= threshold
            if accepted:
                (tp if r["correct"] == "1" else fp).append((q, int(r["match"])))
            elif r["has_loop"] == "1":
                missed.append((q, r.get("category", "")))
    fig, ax = plt.subplots(figsize=(7, 7))
    ax.plot(xs, ys, color="0.6", linewidth=1, label="trajectory")
    # A revisit along the same street gives a line of almost no length: the query is also
    # marked with a dot, and the line to its match is drawn.
    for pairs, colour, name in [(tp, "tab:green", "true loop closure"),
                                (fp, "tab:red", "false loop closure")]:
        for q, m in pairs:
            if m in pos:
                ax.plot([pos[q][0], pos[m][0]], [pos[q][1], pos[m][1]], color=colour,
                        linewidth=1.0, alpha=0.8)
        if pairs:
            ax.scatter([pos[q][0] for q, _ in pairs], [pos[q][1] for q, _ in pairs], s=10,
                       color=colour, label=f"{name} (query)", zorder=4)
    for category, (colour, name) in CATEGORIES.items():
        mine = [q for q, c in missed if c == category]
        if mine:
            ax.scatter([pos[q][0] for q in mine], [pos[q][1] for q in mine], s=6, color=colour,
                       label=f"missed: {name} ({len(mine)})", zorder=3)
    other = [q for q, c in missed if c not in CATEGORIES]
    if other:
        ax.scatter([pos[q][0] for q in other], [pos[q][1] for q in other], s=6,
                   color="tab:orange", label="missed loop", zorder=3)
    finish_map(fig, ax, f"{key[0]} ({'verified' if key[1] else 'retrieval'}) at its max-F1 "
               f"threshold {threshold:g}: {len(tp)} true, {len(fp)} false, {len(missed)} missed",
               out)


def read_tum(path):
    xs, ys = [], []
    with open(path) as f:
        for line in f:
            if line.startswith("#") or not line.strip():
                continue
            v = line.split()
            xs.append(float(v[1]))
            ys.append(float(v[2]))
    return xs, ys


def plot_optimised(summary, queries_csv, out):
    """Ground truth, odometry and the optimised trajectory of the best verified configuration
    that ran the backend; False when none did."""
    rows = [c for c in summary["configurations"] if "trajectory" in c]
    if not rows or "backend" not in summary:
        return False
    best = max(rows, key=lambda c: c["max_f1"])
    gx, gy = [], []
    with open(queries_csv, newline="") as f:
        for r in csv.DictReader(f):
            if r["config"] == best["name"] and r["verification"] == "on" and r["x"] != "":
                gx.append(float(r["x"]))
                gy.append(float(r["y"]))
    ox, oy = read_tum(summary["backend"]["odometry"])
    px, py = read_tum(best["trajectory"]["optimised_tum"])
    t = best["trajectory"]
    fig, ax = plt.subplots(figsize=(7, 7))
    ax.plot(gx, gy, color="k", linewidth=1.2, label="ground truth")
    ax.plot(ox, oy, color="tab:red", linewidth=1, label=f"odometry (ATE {t['ate_odometry_m']:.2f} m)")
    ax.plot(px, py, color="tab:blue", linewidth=1,
            label=f"optimised with {t['loop_edges']} closures (ATE {t['ate_optimised_m']:.2f} m)")
    finish_map(fig, ax, f"Reference backend on {best['name']}'s verified closures\n"
               f"({t['loop_edges_downweighted']} of them down-weighted by the robust loss)", out)
    return True


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("eval_dir")
    p.add_argument("out_dir", nargs="?")
    p.add_argument("--trajectory-config", help="NAME[:retrieval|:verified]")
    a = p.parse_args()
    out = a.out_dir or a.eval_dir
    os.makedirs(out, exist_ok=True)
    with open(os.path.join(a.eval_dir, "summary.json")) as f:
        summary = json.load(f)
    curves = read_curves(os.path.join(a.eval_dir, "pr_curves.csv"), summary["gt_distance_m"])
    plot_pr(summary, curves, os.path.join(out, "pr_curves.png"))
    plot_f1(summary, os.path.join(out, "max_f1.png"))
    plot_timing(summary, os.path.join(out, "timing.png"))
    plot_trajectory(summary, os.path.join(a.eval_dir, "queries.csv"), a.trajectory_config,
                    os.path.join(out, "trajectory.png"))
    names = "pr_curves.png, max_f1.png, timing.png, trajectory.png"
    if plot_optimised(summary, os.path.join(a.eval_dir, "queries.csv"),
                      os.path.join(out, "optimised.png")):
        names += ", optimised.png"
    print(f"plot_evaluation: {names} in {out}")


if __name__ == "__main__":
    main()
