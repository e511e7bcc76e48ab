"""Small synthetic sessions with controlled statistics, for tests and quick checks.

Not a model of a person (that is the synthetic operator's job): a few lines of
gaze statistics loosely shaped after §3.4 (a planning glance at the place
target, then the pick target with glances at the gripper and distractors;
after the grasp the picked object, then the place target), so that the
pipeline bags -> trials -> features -> GHMMs -> metrics can be tested with
known answers. It produces the same message types the live graph records
(AoiLikelihoods, sensor_msgs/Joy, TrialEvent) and writes them with BagWriter
in the one bag schema.

Knobs a test controls: number of pickables n and place targets m, the AoI
column order in the message, the blink rate (invalid samples), the
informativeness of gaze (`target_share`), and `label_noise` (the fraction of
trials whose recorded targets are replaced by random ones, so the gaze no
longer tells the label: a metric that still scores high would be broken).
"""
from dataclasses import dataclass

import numpy as np

AOI_RATE_HZ = 100.0
JOY_RATE_HZ = 90.0


@dataclass
class SessionSpec:
    n_pick: int = 3
    n_place: int = 3
    trials: int = 12
    configuration: str = "lined_up"
    participant: str = "op1"
    seed: int = 0
    # fraction of a phase's fixations on its target (after the opening glances)
    target_share: float = 0.75
    blink_prob: float = 0.004       # per-sample probability that a blink (0.1 s invalid) starts
    label_noise: float = 0.0        # fraction of trials whose recorded labels are random
    # permutation of the 2n+... AoI columns in the message ('' = canonical)
    column_order: tuple = ()
    rest_s: float = 1.0
    t0: float = 10.0


def _aoi_meta(spec):
    names = ["a%d" % i for i in range(spec.n_pick)] + ["b%d" % j
                                                       for j in range(spec.n_place)] + ["R"]
    kinds = [0] * spec.n_pick + [1] * spec.n_place + [2]
    indices = list(range(spec.n_pick)) + list(range(spec.n_place)) + [0]
    objects = ["cylinder_%d" % i for i in range(spec.n_pick)] + \
              ["place_%d" % j for j in range(spec.n_place)] + ["gripper"]
    order = list(spec.column_order) if spec.column_order else list(range(len(names)))
    return [names[k] for k in order], [kinds[k] for k in order], [indices[k] for k in order], \
        [objects[k] for k in order], order


def _fixations(rng, duration, first, target, others, share):
    """A list of (aoi, duration) filling `duration`: `first` glances, then mostly `target`."""
    out, t = [], 0.0
    for a in first:
        d = rng.uniform(0.2, 0.4)
        out.append((a, d))
        t += d
    while t < duration:
        a = target if rng.random() < share else others[rng.integers(len(others))]
        d = rng.gamma(5.0, 0.3 / 5.0) + 0.08
        out.append((a, d))
        t += d
    return out


def _likelihood_row(rng, n_aoi, col):
    row = np.abs(rng.normal(0.0, 0.01, n_aoi))
    if col is not None:
        row[col] = np.clip(rng.normal(0.8, 0.1), 0.3, 1.0)
    return row


def session(spec):
    """Messages of one synthetic session.

    Returns dict with "aoi" [(t, fields)], "joy" [(t, pressed)], "events"
    [(t, fields)] as plain data and "truth" (per trial: true targets), built into
    ROS messages by `to_messages`.
    """
    rng = np.random.default_rng(spec.seed)
    names, kinds, indices, objects, order = _aoi_meta(spec)
    canon_col = {}  # canonical AoI name -> message column
    canon_names = ["a%d" % i for i in range(spec.n_pick)] + ["b%d" % j
                                                             for j in range(spec.n_place)] + ["R"]
    for col, k in enumerate(order):
        canon_col[canon_names[k]] = col
    n_aoi = len(names)
    gaze_plan = []   # (t_start, t_end, canonical aoi name)
    events = []
    grasp_intervals = []
    truth = []
    t = spec.t0
    # rest before the first trial: gaze anywhere
    for a, d in _fixations(rng, spec.rest_s, [], "R", canon_names, 0.2):
        gaze_plan.append((t, t + d, a))
        t += d
    for k in range(spec.trials):
        i = int(rng.integers(spec.n_pick))
        j = int(rng.integers(spec.n_place))
        ri, rj = i, j
        if rng.random() < spec.label_noise:
            ri, rj = int(rng.integers(spec.n_pick)), int(rng.integers(spec.n_place))
        truth.append((i, j))
        tid = k + 1
        common = dict(trial_id=tid, scene_name=spec.configuration,
                      configuration=spec.configuration,
                      pick_target=ri, place_target=rj, seed=spec.seed)
        t_start = t
        events.append((t_start, dict(common, event=2, intention="pick_%d" % ri, grasp_attempts=0)))
        pick_d = rng.uniform(1.8, 2.8)
        pick_others = ["a%d" % q for q in range(spec.n_pick) if q != i] + ["R", "R"]
        for a, d in _fixations(rng, pick_d, ["b%d" % j], "a%d" % i, pick_others,
                               spec.target_share):
            gaze_plan.append((t, t + d, a))
            t += d
        t_grasp = t
        events.append((t_grasp,
                       dict(common, event=3, intention="place_%d" % rj, grasp_attempts=1)))
        place_d = rng.uniform(1.8, 2.8)
        place_others = ["R", "R",
                        "a%d" % i] + ["b%d" % q for q in range(spec.n_place) if q != j][:1]
        check = ["a%d" % i] * 2   # visual check of the grasp (§3.4)
        for a, d in _fixations(rng, place_d, check, "b%d" % j, place_others, spec.target_share):
            gaze_plan.append((t, t + d, a))
            t += d
        t_end = t
        grasp_intervals.append((t_grasp, t_end))
        events.append((t_end, dict(common, event=6, intention="", grasp_attempts=1, success=True,
                                   failure_reason=0)))
        for a, d in _fixations(rng, spec.rest_s, [], "R", canon_names, 0.3):
            gaze_plan.append((t, t + d, a))
            t += d
    t_stop = t
    aoi = []
    ts = np.arange(spec.t0, t_stop, 1.0 / AOI_RATE_HZ)
    p = 0
    blink_until = -1.0
    for tk in ts:
        while p < len(gaze_plan) - 1 and gaze_plan[p][1] <= tk:
            p += 1
        if tk >= blink_until and rng.random() < spec.blink_prob:
            blink_until = tk + 0.1
        valid = tk >= blink_until
        row = _likelihood_row(rng, n_aoi, canon_col[gaze_plan[p][2]]) if valid else np.zeros(n_aoi)
        aoi.append((float(tk),
                    dict(names=names, object_names=objects, kinds=kinds, indices=indices,
                         likelihoods=row.tolist(), visible_fraction=[1.0] * n_aoi,
                         valid=bool(valid), status=0 if valid else 1, sigma_deg=2.0)))
    joy = []
    tj = spec.t0 + 0.0037  # the controller's clock is not aligned to the eye tracker's
    while tj < t_stop:
        pressed = any(a <= tj < b for a, b in grasp_intervals)
        joy.append((float(tj), bool(pressed)))
        tj += 1.0 / JOY_RATE_HZ
    return dict(aoi=aoi, joy=joy, events=events, truth=truth, t_stop=t_stop)


def _stamp(t):
    from builtin_interfaces.msg import Time

    ns = int(round(t * 1e9))
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def to_messages(data):
    """Plain session data -> {"aoi": [AoiLikelihoods], "joy": [Joy], "events": [TrialEvent]} (rclpy
    types)."""
    from gaze_intent_msgs.msg import AoiLikelihoods, TrialEvent
    from sensor_msgs.msg import Joy
    from std_msgs.msg import Header

    aoi = []
    for t, f in data["aoi"]:
        aoi.append(AoiLikelihoods(header=Header(stamp=_stamp(t), frame_id="viewer"), **f))
    joy = [Joy(header=Header(stamp=_stamp(t)), axes=[1.0 if p else 0.0], buttons=[1 if p else 0])
           for t, p in data["joy"]]
    events = [TrialEvent(header=Header(stamp=_stamp(t), frame_id="world"), **f)
              for t, f in data["events"]]
    return dict(aoi=aoi, joy=joy, events=events)


def write_bag(path, spec, data=None):
    """Write one synthetic session to a bag folder (participant in metadata). Returns the
    messages."""
    from rclpy.serialization import serialize_message

    from gaze_intent_nodes.bag.schema import CONTROLLER_JOY, GAZE_AOI, WORLD_TRIAL
    from gaze_intent_nodes.bag.writer import BagWriter

    msgs = to_messages(data if data is not None else session(spec))
    with BagWriter(str(path)) as w:
        w.set_metadata("participant", spec.participant)
        items = [(m.header.stamp, GAZE_AOI, m) for m in msgs["aoi"]] + \
                [(m.header.stamp, CONTROLLER_JOY, m) for m in msgs["joy"]] + \
                [(m.header.stamp, WORLD_TRIAL, m) for m in msgs["events"]]
        items.sort(key=lambda x: (x[0].sec, x[0].nanosec))
        for st, topic, m in items:
            # receive time a little after the stamp, as a recorder would see it
            w.write(topic, st.sec * 1_000_000_000 + st.nanosec + 2_000_000, serialize_message(m))
    return msgs
