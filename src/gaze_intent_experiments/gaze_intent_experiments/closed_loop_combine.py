"""Pool the trials of several closed-loop runs into one report (closed_loop's tables).

    python -m gaze_intent_experiments.closed_loop_combine OUT RUN[:MODE=LABEL][@OFFSET] ...

Each RUN directory holds a closed_loop run's trials.json. `:MODE=LABEL` takes only that
run's trials of MODE, renamed LABEL (so that variants run with `--set` stand
beside each other: `screening/full_align:blend=blend+full_align`).
`@OFFSET` adds to the paired session numbers, so that the paired batches
of two seeds pool without their sessions being taken for the same trial (the
paired difference pairs by operator, configuration and session). Writes
OUT/combined.{json,md} and combined_trials.json.
"""
import json
import os
import sys
from typing import List

from gaze_intent_experiments.closed_loop import summarise_modes, tables


def load_run(item: str) -> List[dict]:
    """The trial records of one RUN_DIR[:MODE=LABEL][@SESSION_OFFSET] item."""
    item, _, offset = item.partition("@")
    path, _, relabel = item.partition(":")
    src = label = None
    if relabel:
        src, eq, label = relabel.partition("=")
        if not eq or not src or not label:
            raise ValueError("%r: expected RUN_DIR:MODE=LABEL" % item)
    with open(os.path.join(path, "trials.json")) as f:
        recs = json.load(f)
    out = []
    for r in recs:
        if src is not None:
            if r["mode"] != src:
                continue
            r = dict(r, mode=label)
        if offset and "session" in r:
            r = dict(r, session=r["session"] + int(offset))
        out.append(r)
    return out


def combine(out_dir: str, items: List[str]) -> dict:
    """Pool the runs' trials; write OUT_DIR/combined.{json,md}; return the summary."""
    recs = [r for item in items for r in load_run(item)]
    modes = []
    for r in recs:
        if r["mode"] not in modes:
            modes.append(r["mode"])
    # off first, then the modes in the arbitration's order, then the relabelled variants
    order = ["off", "blend", "expected", "autopilot"]
    modes = sorted(modes, key=lambda m: (order.index(m) if m in order else len(order), m))
    confs = sorted({r["configuration"] for r in recs})
    res = summarise_modes(recs, modes, confs, True)
    os.makedirs(out_dir, exist_ok=True)
    with open(os.path.join(out_dir, "combined.json"), "w") as f:
        json.dump(dict(res, _meta={"runs": list(items)}), f, indent=1)
    with open(os.path.join(out_dir, "combined_trials.json"), "w") as f:
        json.dump(recs, f, indent=1)
    header = "# Pooled closed-loop runs\n\n" + "\n".join("- `%s`" % i for i in items) + "\n"
    with open(os.path.join(out_dir, "combined.md"), "w") as f:
        f.write(tables(res, header))
    return res


def main(argv=None) -> int:
    """Command line: OUT_DIR RUN_DIR[:MODE=LABEL][@SESSION_OFFSET] ..."""
    args = list(sys.argv[1:] if argv is None else argv)
    if len(args) < 2:
        print(__doc__, file=sys.stderr)
        return 2
    combine(args[0], args[1:])
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
