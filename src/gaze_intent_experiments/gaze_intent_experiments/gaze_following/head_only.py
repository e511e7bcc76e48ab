"""Head pose instead of an eye tracker (issue 22): how close does a head-only estimator come?

For each bag the operator's head is rebuilt from its recorded /operator/eye with
the operator's profile (operator.head.replay_head: the model and seed rule the
synthetic_operator node publishes /operator/head with). A head gaze follower
(seed 004's learner, gaze_following.head_follower) learns from the training
operators' lined-up bags, the eye tracker's /gaze/sample being its reward, over
the first `train_fraction` of each bag's time; then, frozen, it is the gaze
source of the eye tracker's AoI analysis (source "head", as the gaze_follower
node runs it) on the unseen operators' bags. For each of those, two bags are
written over the same span: head/<bag> with the head-only /gaze/aoi and eye/<bag>
with the recorded one, each beside the original /teleop/controller/joy,
/world/trial and custom_data. The same trials of both are scored with the
committed GHMMs at each model's calibrated κ (kappa.score_set, the evaluation's
scorer), and again at the κ that gives head-only the eye tracker's
predictability.

    python -m gaze_intent_experiments.gaze_following.head_only --bags /work/data/paper \
        --out /tmp/head_bags --until-s 130

The AoI analysis of every sample is the cost (~1 ms of CPU per sample on an idle
core); `--until-s` bounds each bag's span (sim seconds from its start).
Writes reports/<report>/head_only.{json,md}; --out must not exist.
"""

import argparse
import json
import math
import os
import sys
import time

import numpy as np

from gaze_intent_core.gaze_following.head_follower import FollowerConfig, HeadGazeFollower
from gaze_intent_core.timing import stamp_to_sec
from gaze_intent_nodes.bag.schema import (CONTROLLER_JOY, GAZE_AOI, GAZE_SAMPLE, OPERATOR_EYE,
                                          WORLD_GRIPPER_POSE, WORLD_SCENE, WORLD_TRIAL)
from gaze_intent_experiments.intent.dataset import bag_metadata, find_bags

EYE, GAZE, AOI = OPERATOR_EYE, GAZE_SAMPLE, GAZE_AOI
SCENE, GRIPPER, JOY, TRIAL = WORLD_SCENE, WORLD_GRIPPER_POSE, CONTROLLER_JOY, WORLD_TRIAL
KEEP = (JOY, TRIAL)
SIGMA_DEG = 8.0


def _stamp(m):
    return stamp_to_sec(m.header.stamp)


def _profile_of(bag, profiles_dir):
    from teleop_sim_node.operator.profile import load_profile

    op = str(bag_metadata(bag).get("participant", "")) or os.path.basename(bag).split("_")[0]
    return op, load_profile(os.path.join(profiles_dir, op + ".yaml"))


def _messages(bag, topics, until_s=None):
    from rosbags.rosbag2 import Reader

    from gaze_intent_nodes.bag.schema import deserialize

    with Reader(bag) as r:
        conns = [c for c in r.connections if c.topic in topics]
        for c, t_ns, raw in r.messages(connections=conns):
            if until_s is not None and t_ns * 1e-9 > until_s:
                return
            yield c, t_ns, raw, (deserialize(raw, c.msgtype) if c.topic not in KEEP else None)


def _heads(profile, seed):
    from teleop_sim_node.operator.head import HeadModel, head_seed

    return HeadModel(profile.head, np.random.default_rng(head_seed(seed)))


def _fixating(m):
    return bool(m.eyes_open) and m.movement == 0


def _span_s(bag):
    """(start, end) of a bag's messages, in seconds."""
    from rosbags.rosbag2 import Reader

    with Reader(bag) as r:
        return r.start_time * 1e-9, r.end_time * 1e-9


def train_follower(bags, profiles_dir, train_fraction, seed=0):
    """A follower trained on `bags` (eye tracker as the teacher) over each bag's first fraction."""
    follower = HeadGazeFollower(FollowerConfig(), seed=seed)
    offset = 0.0
    for bag in bags:
        _op, prof = _profile_of(bag, profiles_dir)
        start, end = _span_s(bag)
        until = start + train_fraction * (end - start)
        head, h = _heads(prof, seed), None
        last_t = 0.0
        for c, _t, _raw, m in _messages(bag, (EYE, GAZE), until):
            t = _stamp(m)
            last_t = t
            if c.topic == EYE:
                h = head.step(t, (m.direction.x, m.direction.y, m.direction.z), _fixating(m))
            elif m.valid and h is not None:
                follower.learn(
                    offset + t,
                    h.azimuth,
                    h.elevation,
                    (m.direction.x, m.direction.y, m.direction.z),
                )
        offset += last_t + 1.0  # the decision clock runs on across bags
        print(
            "follower: %s up to %.0f s, %d decisions, RMS error %.1f deg"
            % (os.path.basename(bag), until, follower.decisions, follower.error_deg),
            flush=True,
        )
    return follower


def derive_bag(bag, out, follower, profiles_dir, seed=0, until_s=None):
    """Write out/head/<bag> (/gaze/aoi from the head through the follower) and out/eye/<bag> (the
    recorded /gaze/aoi) up to bag time `until_s` (or all); returns the operator and the angular
    errors (deg) of the follower and of the raw head direction against the eye tracker."""
    from rclpy.serialization import serialize_message

    from gaze_intent_nodes.bag.writer import BagWriter
    from gaze_intent_nodes.eye_tracking import EyeTrackerCore

    op, prof = _profile_of(bag, profiles_dir)
    core = EyeTrackerCore.from_params(
        {"source": "head", "sigma_deg": SIGMA_DEG}, reuse_unchanged=True
    )
    core.source.follower = follower
    head = _heads(prof, seed)
    err_follow, err_head = [], []
    name = os.path.basename(bag)
    with BagWriter(os.path.join(out, "head", name)) as w, BagWriter(
        os.path.join(out, "eye", name)
    ) as e:
        for writer, what in ((w, "head-only"), (e, "recorded")):
            for k, v in bag_metadata(bag).items():
                writer.set_metadata(k, str(v))
            writer.set_metadata(
                "derived", "%s /gaze/aoi (gaze_following.head_only) from %s" % (what, bag)
            )
            for topic in (AOI,) + KEEP:
                writer.add_topic(topic)
        for c, t_ns, raw, m in _messages(bag, (EYE, GAZE, SCENE, GRIPPER, AOI) + KEEP, until_s):
            if c.topic in KEEP:
                w.write(c.topic, t_ns, raw)
                e.write(c.topic, t_ns, raw)
            elif c.topic == SCENE:
                core.set_scene(m)
            elif c.topic == GRIPPER:
                core.set_gripper(m)
            elif c.topic == EYE:
                h = head.step(
                    _stamp(m), (m.direction.x, m.direction.y, m.direction.z), _fixating(m)
                )
                core.source.push((h.t, h.azimuth, h.elevation))
            elif c.topic == GAZE and m.valid and core.source.head is not None:
                g = np.array([m.direction.x, m.direction.y, m.direction.z])
                _t, az, el = core.source.head
                a = follower.estimate(az, el)
                err_follow.append(math.degrees(math.acos(min(1.0, float(np.dot(a.direction, g))))))
                hd = (math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el))
                err_head.append(math.degrees(math.acos(min(1.0, float(np.dot(hd, g))))))
            elif c.topic == AOI:
                e.write(AOI, t_ns, raw)
                # a head-based sample at each eye-tracker sample time: windows and stamps match
                for _s, aoi_msg in core.tick(_stamp(m)):
                    w.write(AOI, t_ns, serialize_message(aoi_msg))
    return op, err_follow, err_head


def _derive_job(job):
    bag, out, follower_file, profiles, until_s = job
    until = None if until_s is None else _span_s(bag)[0] + until_s
    return derive_bag(bag, out, HeadGazeFollower.load(follower_file), profiles, until_s=until)


def _summary(errs):
    e = np.asarray(errs, float)
    if e.size == 0:
        return {"n": 0}
    return {
        "n": int(e.size),
        "median_deg": float(np.median(e)),
        "rms_deg": float(np.sqrt(np.mean(e**2))),
    }


def score(out, models_dir, window_s):
    """{model: {configuration: {eye, head, head_at_eye_predictability}}} on the complete trials."""
    from gaze_intent_core.intent.kappa import kappa_for_predictability, rates, score_set
    from gaze_intent_core.intent.models import load_model
    from gaze_intent_experiments.intent.dataset import read_bag

    rows = {}
    for name in ("naive", "semantic"):
        model = load_model(os.path.join(models_dir, name + ".npz"))
        kappa = float(model.metadata.get("kappa", 0.0))
        for bag in sorted(os.listdir(os.path.join(out, "head"))):
            sets = {}
            for src in ("eye", "head"):
                trials = [t for t in read_bag(os.path.join(out, src, bag)).trials if t.clean]
                sets[src] = trials
            keys = {t.key for t in sets["eye"]} & {t.key for t in sets["head"]}
            scored = {}
            for src, trials in sets.items():
                scored[src] = score_set(
                    model, [t for t in trials if t.key in keys], [window_s], 100.0
                )
            if scored["eye"] is None or scored["head"] is None:
                continue
            cfg = "lined_up" if "lined_up" in bag else "triangle"
            acc_e, pred_e = scored["eye"].rates(window_s, kappa)
            acc_h, pred_h = scored["head"].rates(window_s, kappa)
            top = scored["head"].top[window_s]
            k_match = kappa_for_predictability(top, pred_e)
            acc_m, pred_m = rates(
                top, scored["head"].best[window_s] == scored["head"].truth, k_match
            )
            rows.setdefault(name, {}).setdefault(cfg, []).append(
                dict(
                    bag=bag,
                    trials=len(keys),
                    kappa=kappa,
                    eye=(acc_e, pred_e),
                    head=(acc_h, pred_h),
                    head_at_eye_predictability=(acc_m, pred_m),
                )
            )
    return rows


def _markdown(result):
    lines = [
        "# Head pose instead of an eye tracker (issue 22)",
        "",
        "Follower: %(decisions)d decisions on %(train)s, AoI sigma %(sigma_deg)g deg."
        % dict(result, train=", ".join(result["train_bags"])),
        "",
        "## Angular error against the eye tracker's gaze (deg)",
        "",
        "| operator | follower median | follower RMS | raw head median | raw head RMS | samples |",
        "|---|---|---|---|---|---|",
    ]
    for op, e in sorted(result["angular_error"].items()):
        f, h = e["follower"], e["raw_head"]
        if f.get("n"):
            lines.append(
                "| %s | %.1f | %.1f | %.1f | %.1f | %d |"
                % (op, f["median_deg"], f["rms_deg"], h["median_deg"], h["rms_deg"], f["n"])
            )
    lines += [
        "",
        "## Intent estimation, accuracy / predictability in % (the same trials)",
        "",
        "| model | bag | trials | eye tracker | head only (same κ) "
        "| head only at the eye's predictability |",
        "|---|---|---|---|---|---|",
    ]
    pct = lambda x: "%.1f / %.1f" % (100 * x[0], 100 * x[1])  # noqa: E731
    for name, cfgs in sorted(result["intent"].items()):
        for cfg, rows in sorted(cfgs.items()):
            for r in rows:
                lines.append(
                    "| %s | %s | %d | %s | %s | %s |"
                    % (
                        name,
                        r["bag"],
                        r["trials"],
                        pct(r["eye"]),
                        pct(r["head"]),
                        pct(r["head_at_eye_predictability"]),
                    )
                )
    return "\n".join(lines) + "\n"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    root = os.environ.get("GAZE_INTENT_ROOT", os.getcwd())
    ap.add_argument("--bags", required=True)
    ap.add_argument("--out", required=True, help="directory for the derived bags (must not exist)")
    ap.add_argument("--report", default="head_only")
    ap.add_argument("--models", default=os.path.join(root, "models"))
    ap.add_argument("--profiles", default=os.path.join(root, "config", "operators"))
    ap.add_argument("--train-operators", nargs="+", default=["op1", "op2"])
    ap.add_argument("--test-operators", nargs="+", default=["op3", "op4"])
    ap.add_argument("--train-fraction", type=float, default=0.5)
    ap.add_argument(
        "--until-s", type=float, default=None, help="span of each test bag, s from its start"
    )
    ap.add_argument("--window-s", type=float, default=0.9)
    ap.add_argument("--jobs", type=int, default=2)
    a = ap.parse_args(argv)
    if os.path.exists(a.out):
        print("error: %s exists; derived bags are never written over" % a.out, file=sys.stderr)
        return 2
    t0 = time.monotonic()
    bags = find_bags(a.bags)
    train = [
        b for b in bags if _profile_of(b, a.profiles)[0] in a.train_operators and "lined_up" in b
    ]
    test = [b for b in bags if _profile_of(b, a.profiles)[0] in a.test_operators]
    follower = train_follower(train, a.profiles, a.train_fraction)
    os.makedirs(a.out)
    follower_file = os.path.join(a.out, "head_follower.npz")
    follower.save(follower_file)
    jobs = [(bag, a.out, follower_file, a.profiles, a.until_s) for bag in test]
    if a.jobs > 1:
        import multiprocessing as mp

        with mp.get_context("fork").Pool(a.jobs) as pool:
            results = list(pool.imap(_derive_job, jobs))
    else:
        results = [_derive_job(j) for j in jobs]
    print("derived %d bags in %.0f s" % (len(results), time.monotonic() - t0), flush=True)
    per_op = {}
    for op, ef, eh in results:
        per_op.setdefault(op, ([], []))
        per_op[op][0].extend(ef)
        per_op[op][1].extend(eh)
    result = {
        "follower_file": follower_file,
        "sigma_deg": SIGMA_DEG,
        "decisions": follower.decisions,
        "train_bags": [os.path.basename(b) for b in train],
        "train_fraction": a.train_fraction,
        "until_s": a.until_s,
        "window_s": a.window_s,
        "angular_error": {
            op: {"follower": _summary(ef), "raw_head": _summary(eh)}
            for op, (ef, eh) in sorted(per_op.items())
        },
        "intent": score(a.out, a.models, a.window_s),
    }
    report_dir = os.path.join(root, "reports", a.report)
    os.makedirs(report_dir, exist_ok=True)
    with open(os.path.join(report_dir, "head_only.json"), "w") as f:
        json.dump(result, f, indent=1)
    with open(os.path.join(report_dir, "head_only.md"), "w") as f:
        f.write(_markdown(result))
    print(_markdown(result))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
