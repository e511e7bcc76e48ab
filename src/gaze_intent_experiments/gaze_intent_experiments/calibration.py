"""Calibration of the operator model against the paper's behavioural statistics.

    python -m gaze_intent_experiments.calibration [--operators op1 op2 op3 op4]
        [--scenes lined_up triangle] [--trials 30] [--seed 1] [--json out.json]

Runs closed-loop trials (PyBullet world core + trial protocol + this operator +
the AoI analysis, in one process, at 100 Hz) and prints, next to the paper's
numbers (Fuchs & Belardinelli 2021, §3.4):
- pick success per configuration and position (lined-up 71.4/88.9/79.6 %,
  triangle 68.6/88.6/85.2 %). A pick counts as successful when the target was
  held at the first press ("in a failed trial no grasp or more than one grasp
  could occur", §3.4); toppled/too-many-attempts trials fail.
- picking time (cue to grasp press) of successful picks per position; Fig. 7:
  the rearmost position takes longest (the figure's values are not in the text,
  only the ordering and the t-tests).
- the share of gaze time per semantic AoI (pick target, pick distractors, place
  target, place distractors, robot) in the pick and in the place phase
  (Figs. 5-6). The figures' values are not in the text either; the text says:
  the task's target dwells longest, the robot gets "a discrete amount" and in
  pick shares much with the pick target, the place target is "briefly looked
  at" in pick, pick distractors get some attention in pick (more when close),
  place distractors "do not receive any attention", and the pick target is
  still looked at for "about the initial 30 %" of the place phase (so its share
  of the place phase is at least ~25 %). PAPER_SHARES
  below writes that reading down as approximate targets; treat them as such.
A sample is assigned to the AoI with the highest likelihood (§3.4: "the AoI
collecting the highest likelihood is considered the one currently looked at"),
to none when every likelihood is below `min_likelihood` (gaze off all objects)
or the sample is invalid (blink).

The statistics are functions of plain per-trial records (`TrialRecord`), so they
apply unchanged to trials cut from generated or recorded bags. The loop here is
deliberately minimal (no ROS, no device noise beyond a per-trial 0.6 deg eye
tracker offset, Pupil Core's accuracy); the project's fast generator is the
general tool.
"""
import argparse
import json
import math
import os
import sys
from dataclasses import asdict, dataclass, field
from typing import List, Sequence

import numpy as np

SEMANTIC = ("pick_target", "pick_distractors", "place_target", "place_distractors", "robot")

PAPER_PICK_SUCCESS = {"lined_up": (71.4, 88.9, 79.6), "triangle": (68.6, 88.6, 85.2)}
# Approximate reading of Figs. 5-6 from the text (see the module docstring), percent of phase time.
PAPER_SHARES = {
    "pick": {"pick_target": "largest (~40)", "pick_distractors": "some (~10-15)",
             "place_target": "brief (~10)",
             "place_distractors": "~0", "robot": "large, with the target (~30)"},
    # "for about the initial 30 %" of the place phase the picked object is looked at: that alone is
    # ~25-30 % of the phase.
    "place": {"pick_target": "first ~30 % of the phase (~25-30)",
              "pick_distractors": "little (<5)",
              "place_target": "largest (~50)", "place_distractors": "~0",
              "robot": "discrete (~25)"},
}


@dataclass
class TrialRecord:
    """One trial, as any source (this loop, a bag) can provide it."""

    operator: str
    configuration: str
    pick_target: int
    place_target: int
    success: bool                  # the whole trial (protocol outcome)
    failure_reason: int
    grasp_attempts: int            # presses in the pick phase
    grasped: bool                  # the target was held (EVENT_GRASP)
    t_start: float                 # cue (EVENT_TRIAL_START)
    t_grasp: float                 # press that held (EVENT_GRASP), nan if none
    t_end: float                   # EVENT_TRIAL_END
    gaze_t: List[float] = field(default_factory=list)       # gaze sample stamps
    # looked-at AoI name ("a0", "b1", "R") or ""
    gaze_aoi: List[str] = field(default_factory=list)

    @property
    def pick_ok(self):
        return self.grasped and self.grasp_attempts == 1


def looked_at(names, likelihoods, valid=True, min_likelihood=0.05):
    """The AoI looked at in one sample: argmax of the likelihoods, "" if none (§3.4)."""
    if not valid or len(likelihoods) == 0:
        return ""
    k = int(np.argmax(likelihoods))
    return names[k] if likelihoods[k] >= min_likelihood else ""


def semantic_class(aoi, pick, place):
    """Semantic AoI of §3.4 / Fig. 5 for an AoI name in a trial with targets (pick, place)."""
    if not aoi:
        return ""
    if aoi.startswith("R"):
        return "robot"
    kind, idx = aoi[0], int(aoi[1:])
    if kind == "a":
        return "pick_target" if idx == pick else "pick_distractors"
    return "place_target" if idx == place else "place_distractors"


def _phase_samples(rec, phase):
    t = np.asarray(rec.gaze_t)
    if phase == "pick":
        lo, hi = rec.t_start, rec.t_grasp
    else:
        lo, hi = rec.t_grasp, rec.t_end
    sel = (t >= lo) & (t < hi)
    return [rec.gaze_aoi[i] for i in np.flatnonzero(sel)], t[sel], lo, hi


def gaze_shares(records: Sequence[TrialRecord], phase):
    """Percent of the phase's gaze samples per semantic AoI (invalid/none samples excluded),
    pooled."""
    counts = dict.fromkeys(SEMANTIC, 0)
    for r in records:
        if not r.grasped:
            continue
        aois, _, _, _ = _phase_samples(r, phase)
        for a in aois:
            c = semantic_class(a, r.pick_target, r.place_target)
            if c:
                counts[c] += 1
    tot = sum(counts.values())
    return {k: (100.0 * v / tot if tot else float("nan")) for k, v in counts.items()}


def time_course(records, phase, cls, bins=10):
    """Share (%) of samples on semantic class `cls` over normalised phase time (Fig. 6)."""
    hit = np.zeros(bins)
    n = np.zeros(bins)
    for r in records:
        if not r.grasped:
            continue
        aois, t, lo, hi = _phase_samples(r, phase)
        if hi <= lo:
            continue
        b = np.minimum(((t - lo) / (hi - lo) * bins).astype(int), bins - 1)
        for k, a in zip(b, aois):
            c = semantic_class(a, r.pick_target, r.place_target)
            if c:
                n[k] += 1
                hit[k] += c == cls
    return 100.0 * hit / np.maximum(n, 1)


def pick_success(records, configuration, n_positions):
    """(percent successful picks, count) per pick position."""
    out = []
    for i in range(n_positions):
        rs = [r for r in records if r.configuration == configuration and r.pick_target == i]
        out.append((100.0 * sum(r.pick_ok for r in rs) / len(rs) if rs else float("nan"), len(rs)))
    return out


def picking_times(records, configuration, n_positions):
    """(mean, sd, count) of the picking time (cue to grasp) of successful picks per position."""
    out = []
    for i in range(n_positions):
        v = [r.t_grasp - r.t_start for r in records
             if r.configuration == configuration and r.pick_target == i and r.pick_ok]
        out.append((float(np.mean(v)) if v else float("nan"),
                    float(np.std(v)) if v else float("nan"), len(v)))
    return out


# ---------------------------------------------------------------- the closed loop
def run_session(profile, scene_name, n_trials, seed, rate_hz=100.0, aoi_every=2, rest_s=1.0,
                tracker_deg=0.6):
    """Run n_trials closed-loop trials of one operator in one scene; return TrialRecords.

    rest_s: the protocol's rest period (5 s in the paper) is shortened, as the
    operator does nothing then. aoi_every: the AoI analysis runs on every k-th
    step (50 Hz at k = 2) to keep calibration quick.
    """
    from gaze_intent_core.aoi.analysis import AoiAnalyzer
    from gaze_intent_nodes.messages.scene import objects_from_scene_msg
    from teleop_sim_node.nodes.synthetic_operator import objects_from_scene, percept_from_msgs
    from teleop_sim_node.world import protocol as P
    from teleop_sim_node.world.messages import gripper_pose_to_msg, scene_to_msg
    from teleop_sim_node.world.scene import load_scene
    from teleop_sim_node.world.sim import GripperWorld

    from teleop_sim_node.operator.model import OperatorModel

    rng = np.random.default_rng(seed)
    scene = load_scene(scene_name)
    dt = 1.0 / rate_hz
    world = GripperWorld(scene, time_step=dt, seed=int(rng.integers(1 << 31)))
    sched = P.Schedule.random(n_trials, [scene_name], seed=int(rng.integers(1 << 31)))
    proto = P.TrialProtocol(world, sched, P.ProtocolConfig(rest_s=rest_s),
                            seed=int(rng.integers(1 << 31)))
    model = OperatorModel(profile, np.random.default_rng(int(rng.integers(1 << 31))))
    analyzer = AoiAnalyzer()
    records, cur = [], None
    tracker_rng = np.random.default_rng(int(rng.integers(1 << 31)))
    bias = None
    step = 0
    max_t = n_trials * 60.0
    while not proto.finished and world.time < max_t:
        world.step(dt)
        step += 1
        for ev in proto.update():
            if ev.event == P.EVENT_TRIAL_START:
                cur = TrialRecord(profile.name, ev.configuration, ev.pick_target, ev.place_target,
                                  False, 0, 0,
                                  False, ev.t, math.nan, math.nan)
                bias = tracker_rng.normal(0.0, math.radians(tracker_deg) / math.sqrt(2), 2)
            elif cur is not None and ev.event == P.EVENT_GRASP:
                cur.grasped, cur.t_grasp = True, ev.t
                cur.grasp_attempts = ev.grasp_attempts or proto.attempts
            elif cur is not None and ev.event == P.EVENT_TRIAL_END:
                cur.success, cur.failure_reason, cur.t_end = ev.success, ev.failure_reason, ev.t
                if not cur.grasped:
                    cur.grasp_attempts = ev.grasp_attempts
                records.append(cur)
                cur = None
        st = world.state()
        t = world.time
        if step % 2 == 1 or step == 1:
            smsg = scene_to_msg(st, proto.display, proto.trial_id)
            objs = objects_from_scene(smsg)
            aoi_scene = objects_from_scene_msg(smsg)   # the eye tracker's own conversion
        eye, hand = model.update(t, percept_from_msgs(smsg, gripper_pose_to_msg(st), objs))
        world.set_command(hand.position, hand.quat, hand.trigger_pressed)
        if cur is not None:
            if step % aoi_every == 0:
                aoi = ""
                if eye.eyes_open:
                    d = _biased(eye.direction, bias)
                    res = analyzer.analyze(d, aoi_scene)
                    aoi = looked_at(res.names, res.likelihoods)
                cur.gaze_t.append(t)
                cur.gaze_aoi.append(aoi)
    world.close()
    return records, model


def _biased(d, bias):
    """The gaze direction with a per-trial tracker offset (azimuth, elevation) in radians."""
    if bias is None:
        return d
    az = math.atan2(d[1], d[0]) + bias[0]
    el = math.asin(max(-1.0, min(1.0, d[2]))) + bias[1]
    return np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)])


# ---------------------------------------------------------------- CLI
def _fmt(v):
    return " n/a " if v != v else "%5.1f" % v


def report(records, scenes_n):
    lines = []
    lines.append("pick success %% (n)            measured                     paper")
    for conf, n in scenes_n.items():
        ms = pick_success(records, conf, n)
        paper = PAPER_PICK_SUCCESS.get(conf)
        lines.append("  %-9s %s   %s" % (conf, "  ".join("%s (%2d)" % (_fmt(v), c) for v, c in ms),
                                         "/".join("%.1f" % x for x in paper) if paper else "-"))
    lines.append("picking time s, mean (sd) of successful picks; paper Fig. 7: position 0 (rear) "
                 "longest")
    for conf, n in scenes_n.items():
        pt = picking_times(records, conf, n)
        lines.append("  %-9s %s" % (conf, "  ".join("%s (%.2f)" % (_fmt(m), s) for m, s, _ in pt)))
    for phase in ("pick", "place"):
        lines.append("gaze share %% in the %s phase      measured   paper (approx., from the text)"
                     % phase)
        for conf in scenes_n:
            sh = gaze_shares([r for r in records if r.configuration == conf], phase)
            lines.append("  %-9s " % conf
                         + "  ".join("%s %s" % (k, _fmt(sh[k])) for k in SEMANTIC))
        lines.append("  paper     "
                     + "; ".join("%s %s" % (k, v) for k, v in PAPER_SHARES[phase].items()))
    tc = time_course(records, "place", "pick_target")
    lines.append("place phase, %% of gaze on the picked object per tenth: "
                 + " ".join("%.0f" % v for v in tc))
    fails = {}
    for r in records:
        if not r.success:
            fails[r.failure_reason] = fails.get(r.failure_reason, 0) + 1
    lines.append("trials %d, whole-trial success %.0f %%, failures by reason %s"
                 % (len(records), 100.0 * sum(r.success for r in records) / max(1, len(records)),
                    fails))
    return "\n".join(lines)


def default_operator_dir():
    here = os.path.dirname(os.path.abspath(__file__))
    root = os.environ.get("GAZE_INTENT_ROOT") or os.path.abspath(os.path.join(here, "..", "..",
                                                                              ".."))
    return os.path.join(root, "config", "operators")


def main(argv=None):
    from teleop_sim_node.world.scene import load_scene

    from teleop_sim_node.operator.profile import load_profile

    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--operators", nargs="+", default=["op1", "op2", "op3", "op4"])
    ap.add_argument("--scenes", nargs="+", default=["lined_up", "triangle"])
    ap.add_argument("--trials", type=int, default=30, help="trials per operator and scene")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--json", default="", help="write the records' statistics here")
    a = ap.parse_args(argv)
    records = []
    for k, op in enumerate(a.operators):
        path = op if op.endswith(".yaml") else os.path.join(default_operator_dir(), op + ".yaml")
        prof = load_profile(path)
        for j, sc in enumerate(a.scenes):
            recs, _ = run_session(prof, sc, a.trials, seed=a.seed * 1000 + 10 * k + j)
            records += recs
            print("%s %s: %d trials" % (prof.name, sc, len(recs)), file=sys.stderr)
    scenes_n = {load_scene(s).configuration: load_scene(s).n_pick for s in a.scenes}
    print_reports(records, scenes_n, a.json)
    return 0


def print_reports(records, scenes_n, json_path=""):
    """The report pooled, then per operator; the records without their gaze to `json_path` if
    given."""
    print(report(records, scenes_n))
    for op in sorted({r.operator for r in records}):
        print("\n[%s]" % op)
        print(report([r for r in records if r.operator == op], scenes_n))
    if json_path:
        with open(json_path, "w") as fh:
            json.dump([{k: v for k, v in asdict(r).items() if not k.startswith("gaze")}
                       for r in records], fh, indent=1)


if __name__ == "__main__":
    raise SystemExit(main())
