"""Where the time goes and why trials fail, per mode, from closed-loop trial records.

    python -m gaze_intent_experiments.closed_loop_phases OUT.md RUN[:MODE=LABEL][@OFFSET] ...

Reads the runs' trials.json (gaze_intent_experiments.closed_loop, paired design), the
items as closed_loop_combine takes them (`:MODE=LABEL` one mode of a run, renamed;
`@OFFSET` added to its session numbers), and writes OUT.md:

- per mode, the operator's own phases (operator/task.py's log, closed_loop's
  operator_phases_s) grouped into the task's steps: reach (onset + reach), align,
  pick descent (approach), grasp attempts (press + lift + miss + check), transport,
  place descent (place), release; mean seconds per trial over the paired trials
  that succeeded both in the mode and in `off`, beside `off`'s on the same trials,
  with the push-backs (response model) and bumps per trial;
- per mode, the failures grouped by kind (no grasp in time, gave up after the grasp
  attempts, toppled, dropped or fell off the table, released off the disk, not
  upright after the release), over all its trials.

Diagnostics only: the operator's phases are what the synthetic operator thought it was
doing; the arbitration never sees them.
"""
import re
import sys
from collections import Counter
from typing import Dict, List, Sequence

from gaze_intent_experiments.closed_loop_combine import load_run

STEPS = (("reach", ("onset", "reach")), ("align", ("align",)),
         ("pick descent", ("approach",)), ("grasp attempts", ("press", "lift", "miss", "check")),
         ("transport", ("transport",)), ("place descent", ("place",)),
         ("release", ("release",)))
FAILURES = (("no grasp in time", r"^no grasp within"),
            ("gave up after the grasp attempts", r"grasp attempts without a hold"),
            ("toppled before the place", r"toppled"),
            ("dropped / fell off the table", r"fell off the table|dropped"),
            ("released off the disk", r"released .* from disk"),
            ("not upright after the release", r"not upright after the release"))


def steps_of(rec: dict) -> Dict[str, float]:
    """The trial's operator phases summed into STEPS [s]."""
    ph = rec.get("operator_phases_s") or {}
    return {name: sum(ph.get(p, 0.0) for p in parts) for name, parts in STEPS}


def failure_kind(text: str) -> str:
    """The FAILURES group of a trial's failure text ("other: ..." if none matches)."""
    for name, pattern in FAILURES:
        if re.search(pattern, text or ""):
            return name
    return "other: %s" % text


def _key(r: dict) -> tuple:
    return r["operator"], r["configuration"], r.get("session")


def phase_table(recs: List[dict], modes: Sequence[str]) -> List[str]:
    """Markdown rows: per mode the mean seconds per step on the trials successful in it and in
    off (paired), beside off's on the same trials."""
    off = {_key(r): r for r in recs if r["mode"] == "off" and r["success"]}
    names = [n for n, _ in STEPS]
    lines = ["| mode | pairs | " + " | ".join(names) + " | sum | push-backs / trial | "
             "bumps / trial |", "|---" * (len(names) + 5) + "|"]
    for mode in modes:
        if mode == "off":
            continue
        pairs = [(r, off[_key(r)]) for r in recs
                 if r["mode"] == mode and r["success"] and _key(r) in off]
        if not pairs:
            continue
        for label, side in ((mode, 0), ("off (same trials)", 1)):
            st = [steps_of(p[side]) for p in pairs]
            means = [sum(s[n] for s in st) / len(st) for n in names]
            extra = [sum(p[side].get(k, 0) for p in pairs) / len(pairs)
                     for k in ("resists", "bumps")]
            lines.append("| %s | %d | %s | %.2f | %.2f | %.2f |" % (
                label, len(pairs), " | ".join("%.2f" % m for m in means), sum(means), *extra))
    return lines


def failure_table(recs: List[dict], modes: Sequence[str]) -> List[str]:
    """Markdown rows: per mode its trials, successes and failures by kind."""
    lines = ["| mode | trials | success | failures by kind |", "|---|---|---|---|"]
    for mode in modes:
        rs = [r for r in recs if r["mode"] == mode]
        if not rs:
            continue
        kinds = Counter(failure_kind(r["failure"]) for r in rs if not r["success"])
        lines.append("| %s | %d | %d | %s |" % (
            mode, len(rs), sum(r["success"] for r in rs),
            "; ".join("%s %d" % kv for kv in sorted(kinds.items())) or "-"))
    return lines


def report(recs: List[dict]) -> str:
    """The markdown of both tables."""
    modes = sorted({r["mode"] for r in recs}, key=lambda m: (m != "off", m))
    return "\n".join(["## Where the time goes (seconds per trial, paired successful trials)", ""]
                     + phase_table(recs, modes)
                     + ["", "## Failures", ""] + failure_table(recs, modes)) + "\n"


def main(argv=None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if len(args) < 2:
        print(__doc__, file=sys.stderr)
        return 2
    try:
        recs = [r for item in args[1:] for r in load_run(item)]
    except (OSError, ValueError) as exc:
        print("closed_loop_phases: %s" % exc, file=sys.stderr)
        return 2
    text = report(recs)
    with open(args[0], "w") as f:
        f.write(text)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
