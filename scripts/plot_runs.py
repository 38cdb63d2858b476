#!/usr/bin/env python3
"""Plots of the main job (scripts/experiment.sh, scripts/experiment_ros.sh): the learning curves
of the agent trained from the pretrained critic and of the one trained from the same critic before
pretraining, and, where the runs monitored it (ntk.csv), the critic's NTK ratio during training.
One seed each: the band is the spread over the evaluation episodes of each evaluation, not a
confidence interval over seeds (for that, run a study: docs/studies.md).

Usage: plot_runs.py RUN_DIR   (reads sac_pretrained/ and sac_random/, writes learning_curves.png)"""
import csv
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # headless
import matplotlib.pyplot as plt  # noqa: E402

RUNS = (("sac_pretrained", "from the pretrained critic"), ("sac_random", "from the critic before pretraining"))


def read_rows(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def main():
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    run_dir = Path(sys.argv[1])
    with_ntk = all((run_dir / name / "ntk.csv").exists() for name, _ in RUNS)
    fig, axes = plt.subplots(1, 2 if with_ntk else 1, figsize=(11.5 if with_ntk else 6.4, 4.4),
                             squeeze=False)
    for index, (name, label) in enumerate(RUNS):
        colour = plt.cm.tab10(index)
        rows = read_rows(run_dir / name / "eval.csv")
        if not rows:
            sys.exit(f"plot_runs.py: {run_dir / name / 'eval.csv'} holds no evaluation")
        steps = [int(r["step"]) / 1000 for r in rows]
        returns = [[float(v) for k, v in r.items() if k.startswith("return_")] for r in rows]
        ax = axes[0][0]
        ax.plot(steps, [float(r["mean_return"]) for r in rows], color=colour, marker=".",
                label=label)
        ax.fill_between(steps, [min(r) for r in returns], [max(r) for r in returns],
                        color=colour, alpha=0.2, linewidth=0)
        if with_ntk:
            ntk = read_rows(run_dir / name / "ntk.csv")
            axes[0][1].plot([int(r["step"]) / 1000 for r in ntk], [float(r["ratio"]) for r in ntk],
                            color=colour, marker=".", label=label)
    ax = axes[0][0]
    ax.set_title("Evaluation return, one seed\n(band: min-max over the evaluation episodes)",
                 fontsize="medium")
    ax.set_xlabel("environment steps (thousands)")
    ax.set_ylabel("evaluation return")
    ax.grid(alpha=0.3)
    ax.legend(fontsize="small")
    if with_ntk:
        ax = axes[0][1]
        ax.set_title("Critic Q1's NTK on the run's fixed probe\n(smaller: stronger diagonal)",
                     fontsize="medium")
        ax.set_xlabel("environment steps (thousands)")
        ax.set_ylabel("NTK mean |off-diagonal| / mean diagonal")
        ax.grid(alpha=0.3)
        ax.legend(fontsize="small")
    fig.suptitle(f"{run_dir.name}: SAC with and without pretraining (one seed proves nothing)",
                 fontsize="medium")
    fig.tight_layout()
    out = run_dir / "learning_curves.png"
    fig.savefig(out, dpi=110)
    print(f"plot: {out}")


if __name__ == "__main__":
    main()
