"""Per-trial summary of a recorded session bag: outcome, grasp attempts, time to
grasp and to place, and, when the bag holds /intent/estimate, when the right
intention was first recognised and the share of the phase's samples with a
correct estimate.

    python -m gaze_intent_nodes.tools.session_summary BAG [--rates]

A bag that a recorder left behind without closing it (SIGKILL, power loss: no
metadata.yaml, or an MCAP file without its end) is summarised from the complete
MCAP chunks it holds, with one line on stderr saying what is wrong and how to
rebuild it (`python -m gaze_intent_nodes.bag.recover BAG`); the exit code is then
1. A bag with nothing readable is one line and exit code 2.
"""
import argparse
import glob
import os
import struct
import sys
from collections import Counter

from rosbags.rosbag2 import Reader, ReaderError

from gaze_intent_core.timing import stamp_to_sec
from gaze_intent_nodes.bag.schema import INTENT_ESTIMATE, TOPIC_BY_NAME, WORLD_TRIAL, deserialize

E_START, E_GRASP, E_END = 2, 3, 6
FAILURES = {0: "", 1: "toppled", 2: "dropped", 3: "fell off table", 4: "no grasp (timeout)",
            5: "place timeout", 6: "misplaced", 7: "wrong object", 8: "aborted",
            9: "too many attempts"}
READ_TOPICS = (WORLD_TRIAL, INTENT_ESTIMATE)
# what reading a damaged bag raises (rosbags' reader and bag.recover's scan): bad magic or
# structure, records cut short, lengths that overflow
_DAMAGE = (ReaderError, OSError, ValueError, KeyError, IndexError, EOFError, OverflowError,
           struct.error)


class BagError(ValueError):
    """A bag that cannot be summarised; the message names the bag and what is wrong."""


def read_session(bag):
    """(events, estimates, counts, duration_s) of a complete bag; BagError otherwise."""
    events, estimates, counts, duration, problem = load_session(bag)
    if problem:
        raise BagError(problem)
    return events, estimates, counts, duration


def load_session(bag):
    """read_session's tuple and a problem: None for a complete bag; for a bag its recorder
    did not close, the messages of its complete MCAP chunks and the line saying so."""
    if not os.path.isdir(bag):
        raise BagError("bag %s: %s"
                       % (bag, "not a directory (a bag is a folder)" if os.path.exists(bag)
                          else "no such bag"))
    if os.path.isfile(os.path.join(bag, "metadata.yaml")):
        try:
            return _read_complete(bag) + (None,)
        except _DAMAGE as exc:
            why = "its files cannot be read (%s)" % (str(exc).splitlines()[0].rstrip(".")
                                                     or type(exc).__name__)
    else:
        why = "no metadata.yaml (its recorder did not stop cleanly)"
    events, estimates, counts, duration, n_bad, why = _read_chunks(bag, why)
    problem = ("bag %s: %s; summarised from the %d messages of its complete MCAP chunks%s; "
               "python -m gaze_intent_nodes.bag.recover %s rebuilds a complete bag"
               % (bag, why, sum(counts.values()),
                  " (%d undecodable, skipped)" % n_bad if n_bad else "", bag))
    return events, estimates, counts, duration, problem


def _read_complete(bag):
    events, estimates, counts = [], [], Counter()
    with Reader(bag) as r:
        conns = [c for c in r.connections if c.topic in READ_TOPICS]
        for c in r.connections:
            counts[c.topic] = c.msgcount
        t_first, t_last = r.start_time, r.end_time
        for c, t, raw in r.messages(connections=conns):
            _collect(c.topic, deserialize(raw, c.msgtype), events, estimates)
    return events, estimates, counts, (t_last - t_first) * 1e-9 if t_first is not None else 0.0


def _collect(topic, m, events, estimates):
    stamp = stamp_to_sec(m.header.stamp)
    if topic == WORLD_TRIAL:
        events.append((stamp, m))
    else:
        estimates.append((stamp, m.winner_name))


def _read_chunks(bag, why):
    """What the complete records of the bag's MCAP files hold (bag.recover's scan)."""
    from gaze_intent_nodes.bag.recover import scan

    files = sorted(glob.glob(os.path.join(bag, "*.mcap")))
    if not files:
        raise BagError("bag %s: %s, and no .mcap file to read (%s)" % (
            bag, why,
            "a killed sqlite3 recording keeps nothing" if glob.glob(os.path.join(bag, "*.db3"))
            else "not a bag"))
    events, estimates, counts = [], [], Counter()
    channels, times, n_bad, damage = {}, [], 0, []
    for path in files:
        try:
            for item in scan(path):
                if item[0] == "channel":
                    channels[item[1]] = (item[2], item[3])
                    continue
                topic, msgtype = channels.get(item[1], (None, None))
                if topic is None:
                    n_bad += 1
                    continue
                counts[topic] += 1
                times.append(item[2])
                if topic in READ_TOPICS:
                    try:
                        _collect(topic, deserialize(item[3], msgtype), events, estimates)
                    # any damage in one message: skip it, count it
                    except Exception:          # noqa: BLE001
                        n_bad += 1
        except _DAMAGE as exc:                 # what came before the damage is kept
            damage.append("%s: %s" % (os.path.basename(path),
                                      str(exc).splitlines()[0] or type(exc).__name__))
    if not counts:
        raise BagError("bag %s: %s, and its MCAP file holds no complete chunk%s" % (
            bag, why, " (%s)" % "; ".join(damage) if damage else " (nothing was flushed)"))
    if damage:
        why += " (read up to the damage in %s)" % "; ".join(damage)
    events.sort(key=lambda e: e[0])
    estimates.sort(key=lambda e: e[0])
    return events, estimates, counts, (max(times) - min(times)) * 1e-9, n_bad, why


def trials(events):
    out, cur = [], None
    for t, m in events:
        if m.event == E_START:
            cur = {"id": m.trial_id, "scene": m.configuration or m.scene_name,
                   "pick": m.pick_target,
                   "place": m.place_target, "t_start": t, "t_grasp": None}
        elif cur is not None and m.event == E_GRASP and cur["t_grasp"] is None:
            cur["t_grasp"] = t
        elif cur is not None and m.event == E_END:
            cur.update(t_end=t, success=m.success,
                       failure=FAILURES.get(m.failure_reason, str(m.failure_reason)),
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
    """(first correct time after phase start, share of correct samples) for pick and place
    phases."""
    res = {}
    phases = [("pick", "pick_%d" % tr["pick"], tr["t_start"], tr["t_grasp"] or tr["t_end"]),
              ("place", "place_%d" % tr["place"], tr["t_grasp"], tr["t_end"])]
    for name, label, t0, t1 in phases:
        if t0 is None or t1 is None or t1 <= t0:
            continue
        inside = [(t, w) for t, w in estimates if t0 <= t < t1]
        correct = [t for t, w in inside if w == label]
        res[name] = (correct[0] - t0 if correct else None,
                     len(correct) / len(inside) if inside else 0.0)
    return res


def summarize(bag, rates=False, out=None, err=None):
    """Print the summary to out (default stdout); return its rows (BagError if nothing is
    readable). For an incomplete bag the summary is of what is readable, and err (default
    stderr) gets the line saying what is wrong."""
    out, err = out or sys.stdout, err or sys.stderr
    events, estimates, counts, duration, problem = load_session(bag)
    if problem:
        err.write("warning: %s\n" % problem)
    rows = trials(events)
    w = out.write
    w("session %s: %d trials, %.1f s%s\n"
      % (bag, len(rows), duration, " (incomplete bag)" if problem else ""))
    w("%-5s %-9s %-5s %-6s %-8s %-8s %-9s %-9s %s\n"
      % ("trial", "scene", "pick", "place", "success", "attempts",
         "grasp_s", "place_s", "failure"))
    for tr in rows:
        tg = "%.2f" % (tr["t_grasp"] - tr["t_start"]) if tr["t_grasp"] else "-"
        tp = "%.2f" % (tr["t_end"] - tr["t_grasp"]) if tr["t_grasp"] else "-"
        w("%-5d %-9s %-5d %-6d %-8s %-8d %-9s %-9s %s\n"
          % (tr["id"], tr["scene"], tr["pick"], tr["place"],
             "yes" if tr["success"] else "no", tr["attempts"],
             tg, tp, tr["failure"]))
        if estimates:
            w(recognition_line(tr, estimates))
    if rates and duration > 0:
        w("topic rates over %.1f s:\n" % duration)
        for topic in sorted(counts):
            nominal = TOPIC_BY_NAME[topic].rate_hz if topic in TOPIC_BY_NAME else 0
            w("  %-26s %7d msgs %7.1f Hz (nominal %g)\n"
              % (topic, counts[topic], counts[topic] / duration, nominal))
    return rows


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("bag")
    ap.add_argument("--rates", action="store_true")
    a = ap.parse_args(argv)
    err = _Seen(sys.stderr)
    try:
        summarize(a.bag, a.rates, err=err)
    except BagError as exc:
        print("error: %s" % exc, file=sys.stderr)
        return 2
    return 1 if err.used else 0


class _Seen:
    """A stream that notes whether anything was written to it."""

    def __init__(self, stream):
        self.stream, self.used = stream, False

    def write(self, text):
        self.used = True
        self.stream.write(text)


if __name__ == "__main__":
    sys.exit(main())
