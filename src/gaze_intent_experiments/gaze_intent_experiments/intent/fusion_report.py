"""metrics.json, report.md and the figures of `fusion_eval` (fused estimator beside the GHMM)."""
import json
import os

import numpy as np


def _pct(x):
    return "-" if x is None or not np.isfinite(x) else "%.1f" % (100.0 * x)


def _s(x):
    return "never" if x is None or not np.isfinite(x) else "%.2f" % x


def _figures(results, out_dir):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = []
    for c, e in results["configs"].items():
        fig, ax = plt.subplots(1, 2, figsize=(10, 4))
        for m, style in (("fused_uniform", "-o"), ("fused_learned_prior", "--s")):
            r = e[m]["reliability_unseen"]
            ax[0].plot([b["confidence"] for b in r["bins"]], [b["accuracy"] for b in r["bins"]],
                       style, label="%s (ECE %.3f)" % (m, r["ece"]))
        ax[0].plot([0, 1], [0, 1], ":k", lw=1)
        ax[0].set(xlabel="top posterior (bin mean)", ylabel="accuracy", title="reliability, %s, "
                                                                              "op3/op4" % c,
                  xlim=(0, 1), ylim=(0, 1))
        ax[0].legend(fontsize=8)
        for m, style in (("ghmm_naive", "-"), ("fused_uniform", "-"),
                         ("fused_learned_prior", "--")):
            cv = e[m]["kappa_curve_unseen"]
            ax[1].plot([p["predictability"] for p in cv], [p["accuracy"] for p in cv], style,
                       label=m)
        ax[1].axhline(0.95, color="grey", lw=0.8)
        ax[1].axvline(0.80, color="grey", lw=0.8)
        ax[1].set(xlabel="predictability", ylabel="accuracy", title="κ curve, %s, op3/op4" % c,
                  xlim=(0, 1.02), ylim=(0, 1.02))
        ax[1].legend(fontsize=8)
        fig.tight_layout()
        name = "fusion_%s.png" % c
        fig.savefig(os.path.join(out_dir, name), dpi=90)
        plt.close(fig)
        names.append(name)
    sw = results["synthetic_prior_sweep"]
    fig, ax = plt.subplots(figsize=(5, 3.5))
    ks = sorted(int(k) for k in sw)
    ax.plot(ks, [sw[str(k)]["learned"] for k in ks], "--o", label="learned prior (EM)")
    ax.plot(ks, [sw[str(k)]["uniform"] for k in ks], "-s", label="uniform prior")
    ax.set(xlabel="objects on the gaze line", ylabel="MAP accuracy", title="known preference "
                                                                           "(seed 003 Fig. 4g)")
    ax.legend()
    fig.tight_layout()
    fig.savefig(os.path.join(out_dir, "prior_sweep.png"), dpi=90)
    plt.close(fig)
    return names + ["prior_sweep.png"]


def at_predictability(curve, predictability):
    """The accuracy of the curve's point of the lowest predictability at or above the given one
    (None if none reaches it)."""
    pts = [p for p in curve if p["predictability"] >= predictability]
    return min(pts, key=lambda p: p["predictability"])["accuracy"] if pts else None


def write_report(results, out_dir):
    os.makedirs(out_dir, exist_ok=True)
    with open(os.path.join(out_dir, "metrics.json"), "w", encoding="utf-8") as f:
        json.dump(results, f, indent=1, default=float)
    figs = _figures(results, out_dir)
    w = results["weights"]
    lines = ["# Fused gaze + hand estimator beside the naive GHMM (issue 17)", "",
             "`python -m gaze_intent_core.intent.fusion_eval` (module docstring: protocol). "
             "Weights fitted "
             "on op1/op2's calibration trials (%d): %s, hand horizon %.1f s, distance cap %s m, "
             "κ = %.4f (predictability %.0f %% "
             "on those trials). Test: op3/op4 (unseen) and op1/op2's held-out test trials (seen)."
             % (results["fit_trials"], ", ".join("%s %.3f" % kv for kv in w.items()),
                results["horizon_s"], results.get("distance_cap_m"),
                results["kappa"], 100 * results["target_predictability"]), "",
             "| configuration | model | κ | unseen acc % | unseen pred % | first stable correct, "
             "median s "
             "(reached %) | seen acc % | seen pred % |",
             "|---|---|---|---|---|---|---|---|"]
    for c, e in results["configs"].items():
        for m in ("ghmm_naive", "fused_uniform", "fused_learned_prior"):
            b = e[m]
            u, s = b.get("unseen", {}), b.get("seen", {})
            fs = u.get("first_stable_correct", {})
            lines.append("| %s | %s | %.4g | %s | %s | %s (%s) | %s | %s |" % (
                c, m, b["kappa"], _pct(u.get("accuracy")), _pct(u.get("predictability")),
                _s(fs.get("median_s")), _pct(fs.get("reached")), _pct(s.get("accuracy")),
                _pct(s.get("predictability"))))
        for m in ("fused_uniform", "fused_learned_prior"):
            a = e[m]["at_ghmm_predictability"]
            lines.append(
                "| %s | %s at the GHMM's predictability | %.4g | %s | %s | %s (%s) | | |" % (
                    c, m, a["kappa"], _pct(a["accuracy"]), _pct(a["predictability"]),
                    _s(a["first_stable_correct"]["median_s"]),
                    _pct(a["first_stable_correct"]["reached"])))
    lines += ["", "Accuracy at 80 % predictability on op3/op4's κ curve (read off the test "
              "curve, not an operating point): " + ", ".join(
                  "%s %s %s" % (c, m, _pct(at_predictability(e[m]["kappa_curve_unseen"], 0.8)))
                  for c, e in results["configs"].items()
                  for m in ("ghmm_naive", "fused_uniform", "fused_learned_prior"))]
    lines += ["", "ECE of the top posterior on op3/op4 (10 bins): " + ", ".join(
        "%s %s %.3f" % (c, m,
                        e[m]["reliability_unseen"]["ece"]) for c, e in results["configs"].items()
        for m in ("fused_uniform", "fused_learned_prior")), "",
              "Synthetic known preference (MAP accuracy, learned / uniform prior): " + ", ".join(
                  "K=%s %.3f / %.3f" % (k, v["learned"], v["uniform"])
                  for k, v in sorted(results["synthetic_prior_sweep"].items(),
                                     key=lambda kv: int(kv[0]))), ""]
    lines += ["![%s](%s)" % (f, f) for f in figs]
    with open(os.path.join(out_dir, "report.md"), "w", encoding="utf-8") as f:
        f.write("\n".join(lines) + "\n")
