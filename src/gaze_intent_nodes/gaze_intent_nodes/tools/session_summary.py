"""Per-trial summary of a recorded session bag: outcome, grasp attempts, time to
grasp and to place, and, when the bag holds /intent/estimate, when the right
intention was first recognised and the share of the phase's samples with a
correct estimate.

    python -m gaze_intent_nodes.tools.session_summary BAG [--rates]
"""
import argparse
import sys
from collections import Counter

from rosbags.rosbag2 import Reader

from gaze_intent_nodes.bag.schema import TOPIC_BY_NAME, typestore

E_START, E_GRASP, E_END = 2, 3, 6
FAILURES = {0: "", 1: "toppled", 2: "dropped", 3: "fell off table", 4: "no grasp (timeout)",
            5: "place timeout", 6: "misplaced", 7: "wrong object", 8: "aborted", 9: "too many attempts"}


def read_session(bag):
    store = typestore()
    events, estimates, counts = [], [], Counter()
    t_first = t_last = None
    with Reader(bag) as r:
        conns = [c for c in r.connections if c.topic in ("/world/trial", "/intent/estimate")]
        for c in r.connections:
            counts[c.topic] = c.msgcount
        t_first, t_last = r.start_time, r.end_time
        for c, t, raw in r.messages(connections=conns):
            m = store.deserialize_cdr(raw, c.msgtype)
            stamp = m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec
            if c.topic == "/world/trial":
                events.append((stamp, m))
            else:
                estimates.append((stamp, m.winner_name))
    return events, estimates, counts, (t_last - t_first) * 1e-9 if t_first is not None else 0.0


def trials(events):
    out, cur = [], None
    for t, m in events:
        if m.event == E_START:
            cur = {"id": m.trial_id, "scene": m.configuration or m.scene_name, "pick": m.pick_target,
                   "place": m.place_target, "t_start": t, "t_grasp": None}
        elif cur is not None and m.event == E_GRASP and cur["t_grasp"] is None:
            cur["t_grasp"] = t
        elif cur is not None and m.event == E_END:
            cur.update(t_end=t, success=m.success, failure=FAILURES.get(m.failure_reason, str(m.failure_reason)),
                       attempts=m.grasp_attempts)
            out.append(cur)
            cur = None
    return out


def recognition_line(tr, estimates):
    """The summary's per-trial line of when each phase's intention was first recognised."""
    rec = recognition(tr, estimates)
    parts = []
    for ph in ("pick", "place"):
        if ph in rec:
            first, share = rec[ph]
            parts.append("%s: first right after %s, %.0f %% of samples right" % (
                ph, "%.2f s" % first if first is not None else "never", 100 * share))
    return "      intent  " + "; ".join(parts) + "\n"


def recognition(tr, estimates):
    """(first correct time after phase start, share of correct samples) for pick and place phases."""
    res = {}
    phases = [("pick", "pick_%d" % tr["pick"], tr["t_start"], tr["t_grasp"] or tr["t_end"]),
              ("place", "place_%d" % tr["place"], tr["t_grasp"], tr["t_end"])]
    for name, label, t0, t1 in phases:
        if t0 is None or t1 is None or t1 <= t0:
            continue
        inside = [(t, w) for t, w in estimates if t0 <= t < t1]
        correct = [t for t, w in inside if w == label]
        res[name] = (correct[0] - t0 if correct else None, len(correct) / len(inside) if inside else 0.0)
    return res


def summarize(bag, rates=False, out=sys.stdout):
    events, estimates, counts, duration = read_session(bag)
    rows = trials(events)
    w = out.write
    w("session %s: %d trials, %.1f s\n" % (bag, len(rows), duration))
    w("%-5s %-9s %-5s %-6s %-8s %-8s %-9s %-9s %s\n" % ("trial", "scene", "pick", "place", "success", "attempts",
                                                        "grasp_s", "place_s", "failure"))
    for tr in rows:
        tg = "%.2f" % (tr["t_grasp"] - tr["t_start"]) if tr["t_grasp"] else "-"
        tp = "%.2f" % (tr["t_end"] - tr["t_grasp"]) if tr["t_grasp"] else "-"
        w("%-5d %-9s %-5d %-6d %-8s %-8d %-9s %-9s %s\n" % (tr["id"], tr["scene"], tr["pick"], tr["place"],
                                                           "yes" if tr["success"] else "no", tr["attempts"],
                                                           tg, tp, tr["failure"]))
        if estimates:
            w(recognition_line(tr, estimates))
    if rates and duration > 0:
        w("topic rates over %.1f s:\n" % duration)
        for topic in sorted(counts):
            nominal = TOPIC_BY_NAME[topic].rate_hz if topic in TOPIC_BY_NAME else 0
            w("  %-26s %7d msgs %7.1f Hz (nominal %g)\n" % (topic, counts[topic], counts[topic] / duration, nominal))
    return rows


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("bag")
    ap.add_argument("--rates", action="store_true")
    a = ap.parse_args(argv)
    summarize(a.bag, a.rates)
    return 0


if __name__ == "__main__":
    sys.exit(main())
