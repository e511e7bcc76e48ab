"""reports/gaze_following/: report.md, Fig. 6 (performance over training) and Fig. 7
(weights from a head pose to the action values) of seed 004, from the experiment's results."""
import os

import numpy as np

from .experiment import line_of_sight_weights
from gaze_intent_core.gaze_following.world import HEAD_POSES_DEG


def _curve(runs, key):
    """iterations, mean over training runs of the test mean, and the test's standard error
    (the seed's error bars: 10 test repeats) averaged over runs."""
    its = [r["iteration"] for r in runs[0]]
    mean = np.array([[r[key]["mean"] for r in run] for run in runs]).mean(axis=0)
    se = np.array([[r[key]["se"] for r in run] for run in runs]).mean(axis=0)
    return np.asarray(its), mean, se


def write_report(results, figures, folder):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    conds = results["conditions"]
    betas = [k for k in conds["mean_objects_1"]["runs"][0][0] if k.startswith("beta_")]
    fig, axes = plt.subplots(1, len(conds), figsize=(5 * len(conds), 3.6), sharey=True)
    for ax, (name, cond) in zip(np.atleast_1d(axes), conds.items()):
        for key in betas:
            its, mean, se = _curve(cond["runs"], key)
            ax.errorbar(its / 1000, mean, yerr=se, capsize=2,
                        label="test " + key.replace("_", " = "))
        ax.axhline(cond["chance"], color="gray", ls=":", label="chance")
        ax.set_title(name.replace("_", " "))
        ax.set_xlabel("training iterations (K)")
        ax.set_ylim(0, 1)
    np.atleast_1d(axes)[0].set_ylabel("correct first head turns")
    np.atleast_1d(axes)[0].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(os.path.join(folder, "fig6_performance.png"), dpi=110)
    plt.close(fig)

    world, stored = figures["mean_objects_1"]
    it, M, _ = min(stored, key=lambda s: abs(s[0] - 50_000))   # the seed shows iteration 50 K
    fig, axes = plt.subplots(1, 2, figsize=(9, 4))
    for ax, pose_deg in zip(axes, (90.0, 45.0)):
        h = HEAD_POSES_DEG.index(pose_deg)
        wts = line_of_sight_weights(M, world, h)
        sc = ax.scatter(world.bin_xy[:, 0], world.bin_xy[:, 1], c=wts, s=420, cmap="coolwarm",
                        vmin=-np.abs(wts).max(), vmax=np.abs(wts).max())
        los = world.line_of_sight[h]
        ax.scatter(world.bin_xy[los, 0], world.bin_xy[los, 1], s=620, facecolors="none",
                   edgecolors="k")
        c = world.bin_xy[world.caregiver_bin]
        ax.annotate("caregiver", c, ha="center", va="bottom", fontsize=8, xytext=(0, 14),
                    textcoords="offset points")
        ax.plot([0], [0], "k^")
        ax.set_title("caregiver looks at %+g deg (iteration %d K)" % (pose_deg, it // 1000),
                     fontsize=9)
        ax.set_aspect("equal")
        fig.colorbar(sc, ax=ax, shrink=0.7)
    fig.suptitle("weights from the head pose to the action values (circled: its line of sight)",
                 fontsize=9)
    fig.tight_layout()
    fig.savefig(os.path.join(folder, "fig7_weights.png"), dpi=110)
    plt.close(fig)

    lines = ["# Seed 004: learning gaze following by actor-critic", "",
             "`python -m gaze_intent_experiments.gaze_following.experiment` (`make "
             "gaze-following`), %d training runs per condition, %.0f s. Test: correct first head "
             "turns in %d trials, repeated %d times (mean ± standard error of the repeats, "
             "averaged over runs)." % (
                 len(conds["mean_objects_1"]["runs"]), results["seconds"],
                 results["config"]["mean_objects_1"]["test_trials"],
                 results["config"]["mean_objects_1"]["test_repeats"]), "",
             "![performance](fig6_performance.png)", "", "![weights](fig7_weights.png)", ""]
    for name, cond in conds.items():
        lines += ["## %s (chance %.3f)" % (name.replace("_", " "), cond["chance"]), "",
                  "| iteration | " + " | ".join(b.replace("_", " = ") for b in betas) + " |",
                  "|---" * (len(betas) + 1) + "|"]
        for i, row in enumerate(cond["runs"][0]):
            if row["iteration"] % 20_000 and i != len(cond["runs"][0]) - 1:
                continue
            cells = []
            for b in betas:
                vals = [run[i][b]["mean"] for run in cond["runs"]]
                se = np.mean([run[i][b]["se"] for run in cond["runs"]])
                cells.append("%.3f ± %.3f (runs %s)"
                             % (np.mean(vals), se, ", ".join("%.2f" % v for v in vals)))
            lines.append("| %d | %s |" % (row["iteration"], " | ".join(cells)))
        lines.append("")
    with open(os.path.join(folder, "report.md"), "w") as f:
        f.write("\n".join(lines))
