"""report.md and its figures from metrics.json (matplotlib, Agg backend).

Every table puts the paper's number (`paper`) beside ours; a number the paper
does not report is "-". Figures: normalised confusion matrices (Figs. 13, 16,
17), likelihood traces of example trials (Fig. 10), the window sweep (Fig. 12).
"""
import os

import numpy as np

from . import paper
from .metrics import normalized_confusion


def _pct(v):
    return "-" if v is None else "%.1f" % (100.0 * v)


def _get(metrics, model, config, key):
    return (metrics.get(model) or {}).get(config, {}).get(key) if isinstance(metrics.get(model), dict) else None


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def fig_confusion(path, block, title):
    plt = _plt()
    labels = block["labels"]
    C = normalized_confusion(block["confusion"])
    fig, ax = plt.subplots(figsize=(4.6, 4.0))
    im = ax.imshow(C, vmin=0, vmax=1, cmap="Blues")
    ax.set_xticks(range(len(labels)), labels, rotation=45, ha="right", fontsize=8)
    ax.set_yticks(range(len(labels)), labels, fontsize=8)
    for i in range(len(labels)):
        for j in range(len(labels)):
            ax.text(j, i, "%.2f" % C[i, j], ha="center", va="center", fontsize=6,
                    color="white" if C[i, j] > 0.5 else "black")
    ax.set_xlabel("predicted")
    ax.set_ylabel("true")
    ax.set_title(title, fontsize=9)
    fig.colorbar(im, ax=ax, fraction=0.046)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def fig_trace(path, tr, title):
    plt = _plt()
    t = np.asarray(tr["t"])
    ll = np.asarray(tr["ll"], dtype=float)
    fig, ax = plt.subplots(figsize=(7.0, 3.2))
    for j, name in enumerate(tr["intents"]):
        ax.plot(t, ll[:, j], lw=1.0, label=name)
    ax.axhline(tr["kappa"], color="k", lw=0.8, ls=":", label="κ")
    if tr["t_grasp"] == tr["t_grasp"]:
        ax.axvline(tr["t_grasp"], color="grey", lw=1.0, ls="--", label="grasp")
    finite = ll[np.isfinite(ll)]
    if finite.size:
        ax.set_ylim(max(finite.min(), np.percentile(finite, 5) - 50), finite.max() + 20)
    ax.set_xlabel("time since trial start (s)")
    ax.set_ylabel("window log-likelihood")
    ax.set_title("%s  (truth: %s, Δt %.1f s)" % (title, " then ".join(tr["labels"]), tr["window_s"]), fontsize=9)
    ax.legend(fontsize=7, ncol=4, loc="lower right")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def fig_sweep(path, sweep, config):
    plt = _plt()
    fig, ax = plt.subplots(figsize=(5.0, 3.4))
    for name, style in (("naive", "-"), ("semantic", "--")):
        d = (sweep.get(name) or {}).get(config)
        if not d:
            continue
        ws = sorted(d, key=float)
        x = [float(w) for w in ws]
        ax.plot(x, [d[w]["accuracy"] for w in ws], "o" + style, ms=3, color="C0", label="%s accuracy" % name)
        ax.plot(x, [d[w]["predictability"] for w in ws], "s" + style, ms=3, color="C1",
                label="%s predictability" % name)
    opt = paper.WINDOW_OPTIMUM.get(config)
    if opt:
        ax.plot([opt["window_s"]], [opt["accuracy"]], "*", color="C0", ms=10, label="paper naive accuracy")
        ax.plot([opt["window_s"]], [opt["predictability"]], "*", color="C1", ms=10, label="paper naive predictability")
    ax.set_ylim(0, 1)
    ax.set_xlabel("window Δt (s)")
    ax.set_title("window sweep, %s (cf. Fig. 12)" % config, fontsize=9)
    ax.legend(fontsize=6)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def write_report(report_dir, metrics, traces):
    configs = sorted({c for m, v in metrics.items() if m not in ("window_sweep", "dataset") and isinstance(v, dict)
                      for c in v}, key=lambda c: (c not in ("lined_up", "triangle"), c))
    ds = metrics["dataset"]
    L = ["# Intent estimation report", "",
         "Fuchs & Belardinelli 2021 §4 reproduced on `%s`. Paper numbers from `gaze_intent_nodes/intent/paper.py`; "
         "ours / paper, percent. Accuracy = correct / delivered predictions, predictability = samples with a "
         "prediction above κ = %g / samples of the action (§4.2), pooled over all test samples." % (ds["bags"], ds["kappa"]),
         "",
         "Dataset: %d trials (%d clean), operators %s, training operators %s. Windows: %s. A GHMM window of Δt is "
         "the last round(Δt × rate_hz) valid AoI samples (rate_hz %s Hz; invalid samples skipped, not counted); "
         "the fixation baseline's Δt is in seconds." % (
             ds["trials"], ds["clean_trials"], ", ".join(ds["operators"]), ", ".join(ds["training_operators"]),
             ", ".join("%s %.1f s (%s samples)" % (c, w, (ds.get("window_samples") or {}).get(c, "?"))
                       for c, w in ds["windows_s"].items()), "%g" % ds["rate_hz"] if "rate_hz" in ds else "?"), ""]
    L += ["| configuration | test trials | sequences | of them from training operators |", "|---|---|---|---|"]
    for c, d in ds["test_sequences"].items():
        L.append("| %s | %d | %d | %d trials |" % (c, d["trials"], d["sequences"], d["seen_operator_trials"]))
    L += ["", "## Tables 1-2: with and without the grasp-state feature", "",
          "| model | configuration | accuracy | paper | predictability | paper | seen ops acc/pred | unseen ops acc/pred |",
          "|---|---|---|---|---|---|---|---|"]
    for name in ("naive", "naive_no_gs", "semantic", "semantic_no_gs"):
        for c in configs:
            b = (metrics.get(name) or {}).get(c)
            if not b:
                continue
            bo = b.get("by_operator", {})
            grp = ["%s / %s" % (_pct((bo.get(g) or {}).get("accuracy")), _pct((bo.get(g) or {}).get("predictability")))
                   for g in ("seen", "unseen")]
            L.append("| %s | %s | %s | %s | %s | %s | %s | %s |" % (
                name, c, _pct(b["accuracy"]), _pct(paper.accuracy(name, c)), _pct(b["predictability"]),
                _pct(paper.predictability(name, c)), grp[0], grp[1]))
    L += ["", "Chance: 16.7 % with the grasp state, 33.3 % given it (§4.4).", "",
          "## Table 3: fixation baseline", "",
          "| Δt (s) | configuration | accuracy | paper | predictability | paper |", "|---|---|---|---|---|---|"]
    for w in paper.FIXATION_WINDOWS_S:
        name = "fixation_%.1f" % w
        for c in configs:
            b = (metrics.get(name) or {}).get(c)
            if b:
                L.append("| %.1f | %s | %s | %s | %s | %s |" % (w, c, _pct(b["accuracy"]), _pct(paper.accuracy(name, c)),
                                                              _pct(b["predictability"]), _pct(paper.predictability(name, c))))
    L += ["", "## Per intention (with grasp state)", ""]
    for name in ("naive", "semantic"):
        for c in configs:
            b = (metrics.get(name) or {}).get(c)
            if not b:
                continue
            L += ["%s, %s:" % (name, c), "", "| intention | sequences | accuracy | predictability |", "|---|---|---|---|"]
            for k, v in b["per_intention"].items():
                L.append("| %s | %d | %s | %s |" % (k, v["sequences"], _pct(v["accuracy"]), _pct(v["predictability"])))
            L.append("")
    L += ["## Confusion matrices (Figs. 13, 16, 17)", ""]
    for name in ("naive", "semantic", "naive_no_gs", "semantic_no_gs"):
        for c in configs:
            b = (metrics.get(name) or {}).get(c)
            if not b or not b["delivered"]:
                continue
            fn = "confusion_%s_%s.png" % (name, c)
            fig_confusion(os.path.join(report_dir, fn), b, "%s, %s (row-normalised)" % (name, c))
            L.append("![%s %s](%s)" % (name, c, fn))
    L += ["", "## Window sweep (Fig. 12)", "", "Paper optimum (naive): lined-up 0.9 s (78 %% / 77 %%), triangle 1.3 s (75 %% / 78 %%).", ""]
    for c in configs:
        if any((metrics["window_sweep"].get(n) or {}).get(c) for n in ("naive", "semantic")):
            fn = "window_sweep_%s.png" % c
            fig_sweep(os.path.join(report_dir, fn), metrics["window_sweep"], c)
            L.append("![sweep %s](%s)" % (c, fn))
    L += ["", "## Likelihood traces of example trials (Fig. 10)", ""]
    for (name, c), trs in sorted(traces.items()):
        for k, tr in enumerate(trs[:1]):
            fn = "trace_%s_%s_%d.png" % (name, c, k)
            fig_trace(os.path.join(report_dir, fn), tr, "%s, %s, trial %s" % (name, c, tr["trial"]))
            L.append("![trace %s %s](%s)" % (name, c, fn))
    L.append("")
    with open(os.path.join(report_dir, "report.md"), "w", encoding="utf-8") as f:
        f.write("\n".join(L))
