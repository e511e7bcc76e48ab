"""Bags -> trials -> labelled pick and place sequences (paper §3.2, §4.1).

A bag in the project's one schema (`bag.schema`) is read without a ROS
middleware (`rosbags` + the project typestore). From it:

- the continuous AoI stream (`/gaze/aoi`, stamped by header): likelihoods,
  validity and the AoI layout (`features.AoiLayout`, from the message's
  names/kinds/indices); the stream keeps the samples before, between and after
  trials because the live estimator sees a continuous stream and a window near
  a phase start reaches back before it;
- the grasp state at each AoI sample: the latest `/teleop/controller/joy`
  `buttons[0]` with header stamp at or before the AoI stamp (0 before the
  first Joy message: the trigger starts released);
- trials from `/world/trial`: TRIAL_START ... GRASP ... RELEASE ... TRIAL_END,
  cut at the events the paper names (§3.2): the pick phase
  [start, grasp + GRASP_LAG_S) labelled pick_<pick_target>, the place phase
  [grasp + GRASP_LAG_S, release] labelled place_<place_target> ("releasing the
  trigger"; TRIAL_END comes a settle time later, with the trigger released, and
  those samples belong to no action). The pick cut is shifted by the grasp
  feature's lag (`features.GRASP_LAG_S`), and moved back to where the grasp
  feature turns pressed when the world's GRASP stamp is later than the Joy that
  pressed (`PRESS_SEARCH_S`), so that the pick phase sees the trigger released
  and the place phase pressed. A trial that grasped but has no release
  (the cylinder dropped or toppled in transport, a place timeout: the trigger
  was still pressed when it ended) gets a place phase up to TRIAL_END: the
  operator was transporting until then. Such trials are failures, so they are
  never `clean` and enter no training, calibration or test set. A trial never
  grasped is one (failed) pick phase up to TRIAL_END. Plus success, grasp
  attempts, failure reason, configuration, scene name and the participant from
  the bag's metadata.yaml custom_data.

`Trial.clean` is the paper's training filter (§4.1): successful, grasped at the
first attempt, no topple/drop/fall.

The estimator must never see /world/trial; only this offline module reads it.
"""
import os
from dataclasses import dataclass, field

import numpy as np
import yaml

from gaze_intent_core.intent.features import GRASP_LAG_S, AoiLayout
from gaze_intent_core.timing import stamp_to_sec
from gaze_intent_nodes.bag.schema import CONTROLLER_JOY, GAZE_AOI, WORLD_TRIAL

EVENT_TRIAL_START = 2   # TrialEvent.EVENT_*
EVENT_GRASP = 3
EVENT_RELEASE = 5
EVENT_TRIAL_END = 6
FAILURE_NONE = 0


@dataclass
class AoiStream:
    """A run of AoI samples with one layout, in stamp order."""

    layout: AoiLayout
    t: np.ndarray              # (T,) seconds
    likelihoods: np.ndarray    # (T, K) in message column order
    valid: np.ndarray          # (T,) bool
    grasp: np.ndarray          # (T,) float 0/1, aligned by stamp
    bag: str = ""
    participant: str = ""

    def __len__(self):
        return len(self.t)


@dataclass
class Phase:
    """One labelled action of a trial: samples [i0, i1) of `stream`."""

    label: str                 # pick_<i> / place_<j>
    action: str                # "pick" | "place"
    t0: float
    t1: float
    i0: int
    i1: int

    @property
    def n_samples(self):
        return self.i1 - self.i0


@dataclass
class Trial:
    trial_id: int
    bag: str
    participant: str
    configuration: str
    scene_name: str
    pick_target: int
    place_target: int
    success: bool
    grasp_attempts: int
    failure_reason: int
    failure_detail: str
    t_start: float
    t_grasp: float             # nan if no successful grasp
    t_end: float               # nan if the trial never ended in the bag
    t_release: float = float("nan")   # the trigger release after the grasp; nan if none
    stream: AoiStream = field(default=None, repr=False)
    phases: list = field(default_factory=list)

    @property
    def key(self):
        """Identifier unique over a dataset: <bag folder name>/<trial id>."""
        return "%s/%d" % (os.path.basename(os.path.normpath(self.bag)), self.trial_id)

    @property
    def clean(self):
        """The paper's training filter: successful, one grasp attempt, no failure."""
        return (self.success and self.grasp_attempts == 1 and self.failure_reason == FAILURE_NONE
                and len(self.phases) == 2)

    def phase(self, action):
        for p in self.phases:
            if p.action == action:
                return p
        return None


def bag_metadata(path):
    """custom_data of a bag folder's metadata.yaml ({} if none)."""
    meta = os.path.join(path, "metadata.yaml")
    if not os.path.exists(meta):
        return {}
    with open(meta, encoding="utf-8") as f:
        doc = yaml.safe_load(f) or {}
    info = doc.get("rosbag2_bagfile_information", doc)
    return dict(info.get("custom_data") or {})


def find_bags(directory):
    """Bag folders (with a metadata.yaml) at or below `directory`, sorted."""
    if os.path.exists(os.path.join(directory, "metadata.yaml")):
        return [directory]
    out = []
    for root, dirs, files in os.walk(directory):
        if "metadata.yaml" in files:
            out.append(root)
            dirs[:] = []
    if not out:
        raise FileNotFoundError("no bags (folders with metadata.yaml) under %s" % directory)
    return sorted(out)


def _read_messages(path, topics):
    from rosbags.rosbag2 import Reader

    from gaze_intent_nodes.bag.schema import deserialize

    out = {t: [] for t in topics}
    with Reader(path) as reader:
        conns = [c for c in reader.connections if c.topic in out]
        for conn, _t_ns, raw in reader.messages(connections=conns):
            out[conn.topic].append(deserialize(raw, conn.msgtype))
    return out


def grasp_at(aoi_t, joy_t, joy_pressed):
    """Latest joy state with stamp <= each AoI stamp; 0 before the first Joy (trigger released)."""
    joy_t = np.asarray(joy_t, dtype=float)
    if len(joy_t) == 0:
        return np.zeros(len(aoi_t))
    order = np.argsort(joy_t, kind="stable")
    joy_t, pressed = joy_t[order], np.asarray(joy_pressed, dtype=float)[order]
    k = np.searchsorted(joy_t, np.asarray(aoi_t, dtype=float), side="right") - 1
    return np.where(k >= 0, pressed[np.clip(k, 0, None)], 0.0)


def streams_from_messages(aoi_msgs, joy_msgs, bag="", participant=""):
    """`AoiLikelihoods` + Joy messages -> list of AoiStream (a new stream where the layout
    changes)."""
    joy_t = [stamp_to_sec(m.header.stamp) for m in joy_msgs if len(m.buttons) >= 1]
    joy_p = [float(bool(m.buttons[0])) for m in joy_msgs if len(m.buttons) >= 1]
    items = sorted(((stamp_to_sec(m.header.stamp), n, m) for n, m in enumerate(aoi_msgs)),
                   key=lambda x: (x[0], x[1]))
    streams, cur, cur_key = [], [], None
    for t, _, m in items:
        if not len(m.names):
            # no AoI layout: the eye tracker had no scene yet (STATUS_NO_SCENE). Nothing to score,
            # as live: the estimator publishes no estimate for such a sample.
            continue
        key = (tuple(m.names), tuple(int(k) for k in m.kinds), tuple(int(i) for i in m.indices))
        if key != cur_key and cur:
            streams.append((cur_key, cur))
            cur = []
        cur_key = key
        cur.append((t, m))
    if cur:
        streams.append((cur_key, cur))
    out = []
    for key, samples in streams:
        layout = AoiLayout.from_fields(*key)
        t = np.array([s[0] for s in samples])
        valid = np.array([bool(s[1].valid) for s in samples])
        L = np.zeros((len(samples), layout.width))
        for r, (_, m) in enumerate(samples):
            if m.valid and len(m.likelihoods) == layout.width:
                L[r] = m.likelihoods
            else:
                valid[r] = False  # a valid flag with a wrong-sized array cannot be used
        out.append(AoiStream(layout, t, L, valid, grasp_at(t - GRASP_LAG_S, joy_t, joy_p), bag,
                             participant))
    return out


def trials_from_events(events, streams, bag="", participant=""):
    """`TrialEvent` messages + streams -> [Trial] (only trials that started in the bag); phases as
    in the module docstring."""
    events = sorted(events, key=lambda e: (stamp_to_sec(e.header.stamp), e.event))
    open_trials = {}
    trials = []
    for e in events:
        t = stamp_to_sec(e.header.stamp)
        if e.event == EVENT_TRIAL_START:
            open_trials[e.trial_id] = dict(ev=e, t_start=t, t_grasp=np.nan, t_release=np.nan,
                                           grasp_attempts=0)
        elif e.trial_id in open_trials and e.event == EVENT_GRASP:
            tr = open_trials[e.trial_id]
            if np.isnan(tr["t_grasp"]):
                tr["t_grasp"] = t
            tr["grasp_attempts"] = max(tr["grasp_attempts"], int(e.grasp_attempts))
        elif e.trial_id in open_trials and e.event == EVENT_RELEASE:
            tr = open_trials[e.trial_id]
            if not np.isnan(tr["t_grasp"]) and np.isnan(tr["t_release"]) and t >= tr["t_grasp"]:
                tr["t_release"] = t
        elif e.trial_id in open_trials and e.event == EVENT_TRIAL_END:
            tr = open_trials.pop(e.trial_id)
            tr.update(t_end=t, end=e)
            trials.append(tr)
    for tr in open_trials.values():   # started but not ended in this bag
        tr.update(t_end=np.nan, end=None)
        trials.append(tr)
    out = []
    for tr in sorted(trials, key=lambda d: d["t_start"]):
        ev, end = tr["ev"], tr["end"]
        stream = next((s for s in streams if len(s) and s.t[0] <= tr["t_start"] <= s.t[-1]), None)
        if stream is None:
            continue  # no gaze during this trial
        trial = Trial(
            trial_id=int(ev.trial_id), bag=bag, participant=participant,
            configuration=str(ev.configuration or ev.scene_name), scene_name=str(ev.scene_name),
            pick_target=int(ev.pick_target), place_target=int(ev.place_target),
            success=bool(end.success) if end is not None else False,
            grasp_attempts=int(end.grasp_attempts) if end is not None else tr["grasp_attempts"],
            failure_reason=int(end.failure_reason) if end is not None else 255,
            failure_detail=str(end.failure_detail) if end is not None
            else "trial did not end in the bag",
            t_start=tr["t_start"], t_grasp=tr["t_grasp"], t_end=tr["t_end"],
            t_release=tr["t_release"],
            stream=stream)
        trial.phases = phases_of(trial, stream)
        out.append(trial)
    return out


# The world stamps GRASP when it sees the trigger held, some 40 ms after the Joy that
# pressed it was captured (the controller reports 20 ms after capture, plus a world tick);
# the grasp feature follows the Joy stamps. So the pick phase ends where the grasp feature
# turns pressed, if that is before grasp + GRASP_LAG_S and not more than this before the
# grasp event (a press run further back is an earlier, missed attempt).
PRESS_SEARCH_S = 0.1


def phases_of(trial, stream):
    """The labelled phases of a trial on `stream` (module docstring): [Phase]."""
    t = stream.t
    i = lambda x, side="left": int(np.searchsorted(t, x, side=side))  # noqa: E731
    t0, tg, tr, te = trial.t_start, trial.t_grasp, trial.t_release, trial.t_end
    pick = "pick_%d" % trial.pick_target
    if np.isnan(tg):
        # never grasped: the whole trial was a (failed) pick attempt
        return [] if np.isnan(te) else [Phase(pick, "pick", t0, te, i(t0), i(te, "right"))]
    # the cut as the grasp feature sees it (features.GRASP_LAG_S), never past the trial's last
    # event
    last = tr if not np.isnan(tr) else te
    t_cut = tg + GRASP_LAG_S if np.isnan(last) else min(tg + GRASP_LAG_S, last)
    k, lo = i(t_cut), max(i(t0), i(tg - PRESS_SEARCH_S + GRASP_LAG_S))
    while k > lo and stream.grasp[k - 1] >= 0.5:
        k -= 1
    if k < i(t_cut):
        t_cut = float(t[k])
    out = [Phase(pick, "pick", t0, t_cut, i(t0), k)]
    if not np.isnan(last):
        out.append(Phase("place_%d" % trial.place_target, "place", t_cut, last, k,
                         i(last, "right")))
    return out


@dataclass
class BagData:
    path: str
    participant: str
    streams: list
    trials: list


def read_bag(path):
    """One bag folder -> BagData (streams with grasp aligned, trials with phases)."""
    meta = bag_metadata(path)
    participant = str(meta.get("participant", ""))
    msgs = _read_messages(path, (GAZE_AOI, CONTROLLER_JOY, WORLD_TRIAL))
    streams = streams_from_messages(msgs[GAZE_AOI], msgs[CONTROLLER_JOY], path, participant)
    trials = trials_from_events(msgs[WORLD_TRIAL], streams, path, participant)
    return BagData(path, participant, streams, trials)


def load_trials(directory, jobs=1):
    """Every trial of every bag under `directory` (bags read in `jobs` processes)."""
    bags = run_jobs(read_bag, find_bags(directory), jobs)
    return [t for b in bags for t in b.trials]


def _own_session():
    try:
        os.setsid()
    except OSError:
        pass


def _indexed(job):
    fn, k, item = job
    return k, fn(item)


def run_jobs(fn, items, jobs=1, desc=None, unit="job", note=str):
    """[fn(item) for item in items], in `jobs` forked processes when jobs > 1 and there is more
    than one item (fork: the workers share what the parent loaded; each in its own session, so on a
    loaded machine it gets its own CPU share). `fn` must be a module-level function. With `desc`
    a Progress display counts the items as they finish, `note(result)` naming each."""
    from ..progress import Progress

    items = list(items)
    out = [None] * len(items)
    bar = Progress(len(items), desc, unit=unit) if desc else None
    try:
        if int(jobs) > 1 and len(items) > 1:
            import multiprocessing as mp

            n_workers = min(int(jobs), len(items))
            indexed = [(fn, k, x) for k, x in enumerate(items)]
            with mp.get_context("fork").Pool(n_workers, initializer=_own_session) as pool:
                for k, res in pool.imap_unordered(_indexed, indexed):
                    out[k] = res
                    if bar:
                        bar.update(1, note(res))
        else:
            for k, x in enumerate(items):
                out[k] = fn(x)
                if bar:
                    bar.update(1, note(out[k]))
    finally:
        if bar:
            bar.close()
    return out


@dataclass
class Split:
    """The paper's data sets (§4.1), from `split_trials`."""

    train: list                     # [Trial]
    test: dict                      # {configuration: [Trial]}
    # {configuration: [Trial]}: the training operators' other clean trials
    calibration: dict
    # ["<configuration> <operator>: <role> n of m", ...] where counts were not met
    shortfall: list


def _trial_order(t):
    return (os.path.basename(os.path.normpath(t.bag)), t.t_start, t.trial_id)


def split_trials(trials, training_operators, train_configuration, train_trials, test_trials):
    """The count-based split of the paper's protocol (§4.1), deterministic and without a hash.

    Only clean trials (`Trial.clean`) take part. Per (operator, configuration) they are
    taken in recording order (bag, start time): each training operator's first
    `train_trials` of `train_configuration` train; then `test_trials[configuration][operator]`
    of the remaining are test trials; every clean trial of a training operator left after
    that is in the calibration set of its configuration (κ, `kappa`), never in training or
    test. An operator a configuration's `test_trials` does not name gives no test trials
    there; a configuration `test_trials` does not name is tested on every clean trial not
    used for training, and has no calibration set. Where fewer clean trials exist than
    asked for, the set is smaller and `shortfall` says so.
    """
    ops = set(training_operators)
    groups = {}
    for t in sorted((t for t in trials if t.clean), key=_trial_order):
        groups.setdefault((t.configuration, t.participant), []).append(t)
    train, test, cal, short = [], {}, {}, []
    for (config, op), ts in sorted(groups.items()):
        k = 0
        if op in ops and config == train_configuration:
            k = min(int(train_trials), len(ts))
            train += ts[:k]
            if k < int(train_trials):
                short.append("%s %s: train %d of %d" % (config, op, k, int(train_trials)))
        if config in test_trials:
            want = int((test_trials[config] or {}).get(op, 0))
            got = ts[k:k + want]
            if len(got) < want:
                short.append("%s %s: test %d of %d" % (config, op, len(got), want))
            if got:
                test.setdefault(config, []).extend(got)
            if op in ops and ts[k + want:]:
                cal.setdefault(config, []).extend(ts[k + want:])
        elif ts[k:]:
            test.setdefault(config, []).extend(ts[k:])
    return Split(train, test, cal, short)


def split_counts(split):
    """{"train": {intention: sequences}, "test": {configuration: {...}}, "calibration": {...}} plus
    totals."""
    def per_intention(ts):
        c = {}
        for t in ts:
            for p in t.phases:
                c[p.label] = c.get(p.label, 0) + 1
        return dict(sorted(c.items()), total=sum(c.values()), trials=len(ts),
                    by_operator=dict(sorted(_count_ops(ts).items())))
    return {"train": per_intention(split.train),
            "test": {c: per_intention(ts) for c, ts in sorted(split.test.items())},
            "calibration": {c: per_intention(ts) for c, ts in sorted(split.calibration.items())},
            "shortfall": list(split.shortfall)}


def _count_ops(ts):
    c = {}
    for t in ts:
        c[t.participant] = c.get(t.participant, 0) + 1
    return c
