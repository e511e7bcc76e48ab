"""report.md and its figures from metrics.json (matplotlib, Agg backend).

Every table puts the paper's number (`paper`) beside ours; a number the paper
does not report is "-". The report leads with the like-for-like table (accuracy
at the paper's predictability, κ chosen on calibration data), then the κ = 0
tables. Figures: the accuracy-predictability curve over κ with the paper's
point, normalised confusion matrices (Figs. 13, 16, 17), likelihood traces of
example trials (Fig. 10), the window sweep at κ = 0 and at the calibrated κ
(Fig. 12).
"""
import os

import numpy as np

from . import paper
from gaze_intent_core.intent.metrics import normalized_confusion


def _pct(v):
    return "-" if v is None else "%.1f" % (100.0 * v)


def _get(metrics, model, config, key):
    return (metrics.get(model) or {}).get(config, {}).get(key) if isinstance(metrics.get(model),
                                                                             dict) else None


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def figure(report_dir, fn, draw, *args, alt):
    """Draw a figure into report_dir/fn (`draw(path, *args)`); its markdown image line."""
    draw(os.path.join(report_dir, fn), *args)
    return "![%s](%s)" % (alt, fn)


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
    ax.set_title("%s  (truth: %s, Δt %.1f s)"
                 % (title, " then ".join(tr["labels"]), tr["window_s"]), fontsize=9)
    ax.legend(fontsize=7, ncol=4, loc="lower right")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def fig_curve(path, metrics, config):
    """Accuracy over predictability as κ varies (test set), per model, the paper's point marked."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(5.2, 3.8))
    for k, name in enumerate(("naive", "semantic", "naive_no_gs", "semantic_no_gs")):
        b = (metrics.get(name) or {}).get(config)
        if not b or not b.get("kappa_curve"):
            continue
        c = [p for p in b["kappa_curve"] if p["accuracy"] is not None]
        ax.plot([p["predictability"] for p in c], [p["accuracy"] for p in c], "-", lw=1.0,
                color="C%d" % k,
                label=name)
        kc = b.get("kappa_calibrated")
        if kc:
            ax.plot([kc["predictability_at_kappa"]], [kc["accuracy_at_paper_predictability"]], "o",
                    color="C%d" % k,
                    ms=5)
        pa, pp = paper.accuracy(name, config), paper.predictability(name, config)
        if pa is not None:
            ax.plot([pp], [pa], "*", color="C%d" % k, ms=11, mec="k", mew=0.5)
        ax.plot([b["predictability"]], [b["accuracy"]], "x", color="C%d" % k, ms=6)
    ax.set_xlim(0, 1.02)
    ax.set_ylim(0, 1)
    ax.set_xlabel("predictability")
    ax.set_ylabel("accuracy")
    ax.set_title("accuracy vs predictability over κ, %s (o: calibrated κ, x: κ = 0, *: paper)"
                 % config, fontsize=8)
    ax.legend(fontsize=7, loc="lower left")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def fig_sweep(path, sweep, config):
    plt = _plt()
    fig, axes = plt.subplots(1, 2, figsize=(9.0, 3.4), sharey=True)
    for ax, key, title in ((axes[0], None, "κ = 0"),
                           (axes[1], "at_paper_predictability",
                            "κ recalibrated per Δt to the paper's predictability")):
        for name, style in (("naive", "-"), ("semantic", "--")):
            d = (sweep.get(name) or {}).get(config)
            if not d:
                continue
            ws = [w for w in sorted(d, key=float) if key is None or d[w].get(key)]
            x = [float(w) for w in ws]
            v = [d[w] if key is None else d[w][key] for w in ws]
            ax.plot(x, [e["accuracy"] for e in v], "o" + style, ms=3, color="C0",
                    label="%s accuracy" % name)
            ax.plot(x, [e["predictability"] for e in v], "s" + style, ms=3, color="C1",
                    label="%s predictability" % name)
            if key is not None:
                v1 = [d[w]["at_kappa_calibrated"] for w in ws]
                ax.plot(x, [e["accuracy"] for e in v1], "^" + style, ms=3, color="C2",
                        label="%s accuracy, κ of Δt %s held" % (name, "main"))
                ax.plot(x, [e["predictability"] for e in v1], "v" + style, ms=3, color="C3",
                        label="%s predictability, κ held" % name)
        ax.set_title("%s, %s" % (config, title), fontsize=8)
        ax.set_xlabel("window Δt (s)")
        _paper_opt(ax, config)
        ax.set_ylim(0, 1)
        ax.legend(fontsize=5)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _paper_opt(ax, config):
    opt = paper.WINDOW_OPTIMUM.get(config)
    if opt:
        ax.plot([opt["window_s"]], [opt["accuracy"]], "*", color="C0", ms=10)
        ax.plot([opt["window_s"]], [opt["predictability"]], "*", color="C1", ms=10)


MODELS = ("naive", "semantic", "naive_no_gs", "semantic_no_gs")


def _counts_table(ds):
    c = ds.get("counts") or {}
    if not c:
        return []
    keys = ["pick_0", "pick_1", "pick_2", "place_0", "place_1", "place_2"]
    L = ["| set | " + " | ".join(keys) + " | sequences | paper | trials per operator |",
         "|---" * (len(keys) + 4) + "|"]
    rows = [("train (lined-up)", c.get("train") or {}, 160)]
    for conf, d in (c.get("test") or {}).items():
        rows.append(("test %s" % conf, d, {"lined_up": 128, "triangle": 156}.get(conf)))
    for conf, d in (c.get("calibration") or {}).items():
        rows.append(("calibration %s" % conf, d, None))
    for label, d, pap in rows:
        L.append("| %s | %s | %s | %s | %s |"
                 % (label, " | ".join(str(d.get(k, 0)) for k in keys), d.get("total", 0),
                    "-" if pap is None else pap,
                    ", ".join("%s %d" % kv for kv in (d.get("by_operator") or {}).items())))
    L += ["",
          "Paper (§4.1): 160 training sequences, 19-31 per naive model; test 128 lined-up (17-28 "
          "per intention) and 156 triangle (19-33 per intention)."]
    if c.get("shortfall"):
        L += ["", "**Short of the split's counts:** " + "; ".join(c["shortfall"])]
    return L


def write_report(report_dir, metrics, traces):
    configs = sorted({c for m, v in metrics.items()
                      if m not in ("window_sweep", "dataset", "optimum")
                      and isinstance(v, dict) for c in v},
                     key=lambda c: (c not in ("lined_up", "triangle"), c))
    ds = metrics["dataset"]
    L = ["# Intent estimation report", "",
         "Fuchs & Belardinelli 2021 §4 reproduced on `%s`. Paper numbers from "
         "`gaze_intent_experiments/intent/paper.py`; ours / paper, percent. Accuracy = correct / "
         "delivered predictions, predictability = samples with a prediction above κ / samples of "
         "the action (§4.2), pooled over all test samples." % ds["bags"],
         "",
         "Dataset: %d trials (%d clean), operators %s, training operators %s. Windows: %s. A GHMM "
         "window of Δt is the last round(Δt × rate_hz) valid AoI samples (rate_hz %s Hz; invalid "
         "samples skipped, not counted); the fixation baseline's Δt is in seconds." % (
             ds["trials"], ds["clean_trials"], ", ".join(ds["operators"]),
             ", ".join(ds["training_operators"]),
             ", ".join("%s %.1f s (%s samples)"
                       % (c, w, (ds.get("window_samples") or {}).get(c, "?"))
                       for c, w in ds["windows_s"].items()),
             "%g" % ds["rate_hz"] if "rate_hz" in ds else "?"), "",
         "## Data sizes: sequences per intention (split of config/training.yaml)", ""]
    L += _counts_table(ds)
    L += ["", "## Like for like: accuracy at the paper's predictability", "",
          "κ per model and configuration chosen on the calibration set (the training operators' "
          "clean trials in neither training nor test) so that its predictability is the paper's "
          "(Table 2); the test set scored at that κ. The paper's feature units are not given, so "
          "its κ = 0 is not our operating point (the κ = 0 tables follow).", "",
          "| model | configuration | κ | accuracy | paper | predictability (test) | paper | seen "
          "ops acc | unseen ops acc |", "|---|---|---|---|---|---|---|---|---|"]
    for name in MODELS:
        for c in configs:
            b = (metrics.get(name) or {}).get(c)
            kc = (b or {}).get("kappa_calibrated")
            if not kc:
                continue
            bo = kc.get("by_operator", {})
            L.append("| %s | %s | %.1f | **%s** | %s | %s | %s | %s | %s |" % (
                name, c, kc["kappa"], _pct(kc["accuracy_at_paper_predictability"]),
                _pct(paper.accuracy(name, c)),
                _pct(kc["predictability_at_kappa"]), _pct(paper.predictability(name, c)),
                _pct((bo.get("seen") or {}).get("accuracy")),
                _pct((bo.get("unseen") or {}).get("accuracy"))))
    L += ["",
          "Accuracy-predictability curves over κ (test set; o: the calibrated κ, x: κ = 0, *: the "
          "paper):", ""]
    for c in configs:
        if any(((metrics.get(n) or {}).get(c) or {}).get("kappa_curve") for n in MODELS):
            L.append(figure(report_dir, "kappa_curve_%s.png" % c, fig_curve, metrics, c,
                            alt="kappa curve %s" % c))
    L += ["", "## Tables 1-2 at κ = %g: with and without the grasp-state feature" % ds["kappa"],
          "",
          "| model | configuration | accuracy | paper | predictability | paper | seen ops "
          "acc/pred | unseen ops acc/pred |",
          "|---|---|---|---|---|---|---|---|"]
    for name in MODELS:
        for c in configs:
            b = (metrics.get(name) or {}).get(c)
            if not b:
                continue
            bo = b.get("by_operator", {})
            grp = ["%s / %s" % (_pct((bo.get(g) or {}).get("accuracy")),
                                _pct((bo.get(g) or {}).get("predictability")))
                   for g in ("seen", "unseen")]
            L.append("| %s | %s | %s | %s | %s | %s | %s | %s |" % (
                name, c, _pct(b["accuracy"]), _pct(paper.accuracy(name, c)),
                _pct(b["predictability"]),
                _pct(paper.predictability(name, c)), grp[0], grp[1]))
    L += ["", "Chance: 16.7 % with the grasp state, 33.3 % given it (§4.4).", "",
          "## Table 3: fixation baseline", "",
          "| Δt (s) | configuration | accuracy | paper | predictability | paper |",
          "|---|---|---|---|---|---|"]
    for w in paper.FIXATION_WINDOWS_S:
        name = "fixation_%.1f" % w
        for c in configs:
            b = (metrics.get(name) or {}).get(c)
            if b:
                L.append("| %.1f | %s | %s | %s | %s | %s |"
                         % (w, c, _pct(b["accuracy"]), _pct(paper.accuracy(name, c)),
                            _pct(b["predictability"]), _pct(paper.predictability(name, c))))
    L += ["", "## Per intention (with grasp state)", ""]
    for name in ("naive", "semantic"):
        for c in configs:
            b = (metrics.get(name) or {}).get(c)
            if not b:
                continue
            kc = (b.get("kappa_calibrated") or {}).get("per_intention") or {}
            L += ["%s, %s:" % (name, c), "",
                  "| intention | sequences | accuracy, calibrated κ | predictability | "
                  "accuracy, κ = 0 | predictability |", "|---|---|---|---|---|---|"]
            for k, v in b["per_intention"].items():
                w = kc.get(k) or {}
                L.append("| %s | %d | %s | %s | %s | %s |"
                         % (k, v["sequences"], _pct(w.get("accuracy")),
                            _pct(w.get("predictability")), _pct(v["accuracy"]),
                            _pct(v["predictability"])))
            L.append("")
    L += ["## Confusion matrices (Figs. 13, 16, 17), at the calibrated κ", ""]
    for name in MODELS:
        for c in configs:
            b = ((metrics.get(name) or {}).get(c)
                 or {}).get("kappa_calibrated") or (metrics.get(name) or {}).get(c)
            if not b or not b["delivered"]:
                continue
            L.append(figure(report_dir, "confusion_%s_%s.png" % (name, c), fig_confusion, b,
                            "%s, %s (row-normalised)" % (name, c), alt="%s %s" % (name, c)))
    L += ["", "## Window sweep (Fig. 12)", "",
          "Paper optimum (naive, κ = 0): lined-up 0.9 s (78 % / 77 %), triangle 1.3 s (75 % / 78 "
          "%). Ours: the Δt of highest test accuracy at κ = 0, at the main window's calibrated κ "
          "held for every Δt, and at κ recalibrated for each Δt to the paper's predictability (a "
          "fair comparison of windows: the same predictability everywhere). Windows with a "
          "predictability below 10 % are not counted as peaks.", "",
          "| model | configuration | peak, κ = 0 | peak, calibrated κ held | peak at the paper's "
          "predictability |",
          "|---|---|---|---|---|"]
    for name in ("naive", "semantic"):
        for c in configs:
            o = (metrics.get("optimum") or {}).get(name, {}).get(c)
            if not o:
                continue

            def f(e):
                return "-" if not e else "%.1f s: %s / %s" % (e["window_s"], _pct(e["accuracy"]),
                                                              _pct(e["predictability"]))

            L.append("| %s | %s | %s | %s | %s |"
                     % (name, c, f(o.get("kappa_0")), f(o.get("at_kappa_calibrated")),
                        f(o.get("at_paper_predictability"))))
    L += ["", "Tables at our own optimal Δt (the peak at the paper's predictability):", "",
          "| model | configuration | Δt | κ | accuracy | paper | predictability | paper | "
          "accuracy at κ = 0 | predictability |", "|---|---|---|---|---|---|---|---|---|---|"]
    for name in ("naive", "semantic"):
        for c in configs:
            t = ((metrics.get("optimum") or {}).get(name, {}).get(c) or {}).get("tables")
            if not t:
                continue
            a, z = t["at_paper_predictability"], t["kappa_0"]
            L.append("| %s | %s | %.1f | %.1f | %s | %s | %s | %s | %s | %s |" % (
                name, c, t["window_s"], t["kappa"], _pct(a["accuracy"]),
                _pct(paper.accuracy(name, c)),
                _pct(a["predictability"]), _pct(paper.predictability(name, c)),
                _pct(z["accuracy"]),
                _pct(z["predictability"])))
    L.append("")
    for c in configs:
        if any((metrics["window_sweep"].get(n) or {}).get(c) for n in ("naive", "semantic")):
            L.append(figure(report_dir, "window_sweep_%s.png" % c, fig_sweep,
                            metrics["window_sweep"], c, alt="sweep %s" % c))
    L += ["", "## Likelihood traces of example trials (Fig. 10)", ""]
    for (name, c), trs in sorted(traces.items()):
        for k, tr in enumerate(trs[:1]):
            L.append(figure(report_dir, "trace_%s_%s_%d.png" % (name, c, k), fig_trace, tr,
                            "%s, %s, trial %s" % (name, c, tr["trial"]),
                            alt="trace %s %s" % (name, c)))
    L.append("")
    with open(os.path.join(report_dir, "report.md"), "w", encoding="utf-8") as f:
        f.write("\n".join(L))
