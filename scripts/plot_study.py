#!/usr/bin/env python3
"""Plots of a study report (written by `ntk_sac study report DIR`): per task, the learning curves
of every condition, mean over seeds with its 95% bootstrap confidence band, and a grid of all
tasks side by side; per task with NTK monitoring (ntk_curves.csv), the critic's NTK ratio and TD
interference against training steps.

Usage: plot_study.py REPORT_DIR [--reference TASK LABEL EVAL_CSV ACTION_REPEAT]...
  reads curves.csv and ntk_curves.csv, writes <task>.png, curves_grid.png and <task>_ntk.png.
  --reference adds to TASK's plots the single run of another learner (e.g. the PyTorch reference
  agent's eval.csv, ntk_sac train's columns), dashed: its steps times ACTION_REPEAT are
  environment steps, as the report's."""
import argparse
import csv
import math
import sys
from collections import defaultdict
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # headless
import matplotlib.pyplot as plt  # noqa: E402


def read_curves(path):
    curves = defaultdict(lambda: defaultdict(list))  # task -> condition -> rows
    with open(path, newline="") as f:
        for row in csv.DictReader(f):
            curves[row["task"]][row["condition"]].append(
                (int(row["step"]), float(row["mean"]), float(row["low"]), float(row["high"]),
                 int(row["seeds"])))
    return curves


def read_reference(path, action_repeat):
    """(environment step, mean return) of one run's eval.csv."""
    with open(path, newline="") as f:
        return [(int(r["step"]) * action_repeat, float(r["mean_return"])) for r in csv.DictReader(f)]


def draw(ax, task, conditions, references=()):
    for label, rows in references:
        ax.plot([r[0] / 1000 for r in rows], [r[1] for r in rows], color="black", linestyle="--",
                marker=".", label=f"{label} (1 run)")
    for index, (condition, rows) in enumerate(conditions.items()):
        rows.sort()
        steps = [r[0] / 1000 for r in rows]
        colour = plt.cm.tab10(index % 10)
        seeds = min(r[4] for r in rows)
        ax.plot(steps, [r[1] for r in rows], color=colour, label=f"{condition} (n={seeds})")
        ax.fill_between(steps, [r[2] for r in rows], [r[3] for r in rows], color=colour,
                        alpha=0.2, linewidth=0)
    ax.set_title(task)
    ax.set_xlabel("environment steps (thousands)")
    ax.set_ylabel("evaluation return (mean over seeds)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize="small")


def read_ntk_curves(path):
    curves = defaultdict(lambda: defaultdict(lambda: defaultdict(list)))  # task/metric/condition
    if not path.exists():
        return curves
    with open(path, newline="") as f:
        for row in csv.DictReader(f):
            curves[row["task"]][row["metric"]][row["condition"]].append(
                (int(row["step"]), float(row["mean"]), float(row["low"]), float(row["high"]),
                 int(row["seeds"])))
    return curves


NTK_AXES = {
    "ratio": ("NTK mean |off-diagonal| / mean diagonal", "smaller: stronger diagonal"),
    "td_interference_ratio": ("TD interference / self-interference",
                              "mean_ij d_i d_j K_ij / mean_i d_i^2 K_ii"),
}


def plot_ntk(out, task, metrics, colours):
    fig, axes = plt.subplots(1, len(NTK_AXES), figsize=(11.5, 4.2), squeeze=False)
    for ax, (metric, (label, note)) in zip(axes.flat, NTK_AXES.items()):
        for condition, rows in metrics.get(metric, {}).items():
            rows.sort()
            steps = [r[0] / 1000 for r in rows]
            colour = colours.setdefault(condition, plt.cm.tab10(len(colours) % 10))
            ax.plot(steps, [r[1] for r in rows], color=colour, marker=".",
                    label=f"{condition} (n={min(r[4] for r in rows)})")
            ax.fill_between(steps, [r[2] for r in rows], [r[3] for r in rows], color=colour,
                            alpha=0.2, linewidth=0)
        ax.set_title(f"{label}\n({note})", fontsize="medium")
        ax.set_xlabel("environment steps (thousands)")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
        ax.legend(fontsize="small")
    fig.suptitle(f"{task}: critic Q1 on the run's fixed probe during training, mean and 95% "
                 "bootstrap CI over seeds", fontsize="medium")
    fig.tight_layout()
    fig.savefig(out / f"{task}_ntk.png", dpi=110)
    plt.close(fig)


def main():
    parser = argparse.ArgumentParser(usage=__doc__.split("Usage: ")[1].split("\n")[0])
    parser.add_argument("report_dir")
    parser.add_argument("--reference", nargs=4, action="append", default=[],
                        metavar=("TASK", "LABEL", "EVAL_CSV", "ACTION_REPEAT"))
    args = parser.parse_args()
    out = Path(args.report_dir)
    curves = read_curves(out / "curves.csv")
    if not curves:
        sys.exit(f"plot_study.py: {out / 'curves.csv'} holds no curves yet")
    # `study report --partial` marks its summary.md: runs under way are cut short, said in titles.
    summary = out / "summary.md"
    partial = " (partial: runs under way)" if summary.exists() and \
        "\n**Partial**" in summary.read_text() else ""
    references = defaultdict(list)
    for task, label, path, repeat in args.reference:
        if task not in curves:
            sys.exit(f"plot_study.py: --reference for task {task}, which the report does not have "
                     f"({', '.join(curves)})")
        try:
            references[task].append((label, read_reference(path, int(repeat))))
        except (OSError, KeyError, ValueError) as e:
            sys.exit(f"plot_study.py: --reference {path}: not an eval.csv with step and "
                     f"mean_return columns, or ACTION_REPEAT {repeat!r} not a whole number ({e})")
    for task, conditions in curves.items():
        fig, ax = plt.subplots(figsize=(6.4, 4.4))
        draw(ax, task, conditions, references[task])
        ax.set_title(f"{task}: mean and 95% bootstrap CI over seeds{partial}",
                     fontsize="medium" if partial else None)
        fig.tight_layout()
        fig.savefig(out / f"{task}.png", dpi=120)
        plt.close(fig)
    columns = min(3, len(curves))
    rows = math.ceil(len(curves) / columns)
    fig, axes = plt.subplots(rows, columns, figsize=(5.2 * columns, 4.0 * rows), squeeze=False)
    for ax, (task, conditions) in zip(axes.flat, curves.items()):
        draw(ax, task, conditions, references[task])
    for ax in list(axes.flat)[len(curves):]:
        ax.axis("off")
    fig.suptitle(f"Learning curves: mean and 95% bootstrap CI over seeds{partial}")
    fig.tight_layout()
    fig.savefig(out / "curves_grid.png", dpi=110)
    plt.close(fig)
    ntk = read_ntk_curves(out / "ntk_curves.csv")
    for task, metrics in ntk.items():
        colours = {c: plt.cm.tab10(i % 10) for i, c in enumerate(curves.get(task, {}))}
        plot_ntk(out, task, metrics, colours)
    print(f"plots: {', '.join(sorted(str(out / (t + '.png')) for t in curves))}, "
          f"{out / 'curves_grid.png'}"
          + "".join(f", {out / (t + '_ntk.png')}" for t in sorted(ntk)))


if __name__ == "__main__":
    main()
