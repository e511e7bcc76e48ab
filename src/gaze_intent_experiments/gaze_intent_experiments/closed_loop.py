"""`make closed-loop`: what assistance buys, measured in closed loop.

    python -m gaze_intent_experiments.closed_loop --models models --report NAME
        [--operators op3 op4] [--configurations lined_up triangle] [--trials 12]
        [--modes off blend expected] [--model-kind semantic] [--estimator model|oracle]
        [--jobs 2] [--paired] [--set NAME=VALUE ...] [--response NAME=VALUE ...]
        [--baseline reports/<name>] [--sweep [response.]NAME=V1,V2,...]

The same synthetic operators, scenes, trial schedules and seeds run through the
in-process loop (datagen.loop.SessionLoop: world, operator, devices, the intent
estimator's EstimatorCore and the arbitration core, with the nodes' parameter
files) once per arbitration mode. Only the mode differs between the runs of one
(operator, configuration), so the operator's draws start identical and every
difference comes from what the assistance did (the operator sees the gripper and
corrects its hand by what it sees, so its later draws diverge).

`--paired`: instead of one session of N trials per (operator, configuration),
N sessions of one trial each (targets cycling through every pick/place pair,
session seed derived from the seed and k). A session's trial then starts from
the same state and draws in every mode, so the modes can be compared trial by
trial: the report adds the paired difference of the time to place (mean and
standard error over the trials successful in both modes). In the default design
the trials after the first of a session diverge between modes (the operator's
later draws depend on what the assistance did), and the difference of two
means over a few dozen trials carries a standard error of ~5 % of the time.

`--set NAME=VALUE` overrides arbitration parameters (config/arbitration.yaml,
validated by core.ArbitrationParams) for the assisted modes: variants of the
policy measured without editing the parameter file (the report's meta names
them). `--baseline DIR` takes the `off` trials from an earlier run's
DIR/trials.json instead of running them again (the same design, seed, trials,
operators and configurations are required, or, paired, the baseline's first sessions;
`off` never reads the arbitration parameters or the estimator, so its trials are
the same): several variants compared against one unassisted run, at half the cost.

`--response NAME=VALUE` overrides a field of every operator's response model
(profile section `response`, operator/response.py: how the operator follows,
lets go of and pushes back against assistance it sees) in the assisted modes;
`off` never runs the response model (a test holds its sessions byte-identical).

`--sweep NAME=V1,V2,...` runs the assisted modes once per value of an
arbitration parameter (`response.NAME`: of the response model) against one
`off` run (the first value's run, reused as the others' baseline), into
reports/<name>/sweep_<NAME>/<value>/, and writes reports/<name>/sweep_<NAME>.{json,md}:
per value, mode and configuration the paired time saved, failed grasps, success
and wrong-goal pulls. Over `confidence_threshold` that is the trade-off curve of
time saved against wrong-goal pulls (also drawn, sweep_<NAME>.png); over the
response fields it is the sensitivity table.

`--estimator oracle` replaces the GHMMs by the trial's ground truth (probability
0.9 on the true intent): an upper bound of what this assistance can do with a
perfect recogniser, to tell recognition errors from assistance errors. The
arbitration never sees ground truth with `--estimator model` (the default).

Per (mode, configuration), over the operators' trials:
- success_rate: trials ending in a successful place.
- failed_grasps_per_trial: presses that held nothing (EVENT_GRASP_ATTEMPT).
- repeated_attempts_per_trial: presses beyond the first before the grasp.
- time_to_grasp_s: cue -> grasp (trials with a grasp); time_to_place_s: cue ->
  release (successful trials); place_phase_s: grasp -> release.
- path_length_m: gripper TCP path, cue -> release or trial end.
- wrong_goal_assist_rate: share of the assisted time (alpha >= 0.05) during
  which the assisted goal was not the true intention; wrong_goal_episodes_per_trial,
  and how each episode ended (withdrawn on the user's disagreement, withdrawn
  because the estimate changed or vanished, switched to the true goal), and the
  success rate of the trials that had one.
- operator_phases_s: where the time goes, from the synthetic operator's own
  log of what it thought it was doing (operator/task.py: onset, reach, align,
  approach, press, lift, miss, check, transport, place, release), mean seconds
  per trial; bumps_per_trial: bumps it saw and reacted to (stop, back off,
  approach again); resists_per_trial: wrong pulls it pushed back against
  (operator/response.py). Diagnostics only: the arbitration never sees them.
- wrong_goal_mean_duration_s: how long a wrong-goal pull lasted until it was
  withdrawn or switched (its recovery time).
Writes reports/<name>/closed_loop.json, closed_loop.md (with the headline
table: paired differences against `off`) and trials.json (per trial).
"""
import argparse
import json
import multiprocessing as mp
import os
import sys
import time
from dataclasses import dataclass, field
from typing import List, Optional

import numpy as np

from gaze_intent_experiments.datagen.loop import REPO, SessionSpec
from gaze_intent_experiments.imitation.assist import VIEW_RATE_HZ, learned_mode
from gaze_intent_experiments.progress import Progress

EV_START, EV_GRASP, EV_ATTEMPT, EV_RELEASE, EV_END = 2, 3, 4, 5, 6
ASSISTED = 0.05
METRICS = ("success_rate", "failed_grasps_per_trial", "repeated_attempts_per_trial",
           "time_to_grasp_s",
           "time_to_place_s", "place_phase_s", "path_length_m", "wrong_goal_assist_rate",
           "wrong_goal_episodes_per_trial", "mean_alpha_assisted", "assisted_time_share")
PHASES = ("onset", "reach", "align", "approach", "press", "lift", "miss", "check", "transport",
          "place", "release")


@dataclass(frozen=True)
class Assistance:
    """What the assisted modes run with, the same in every session (`off` reads none of it)."""

    models: str                     # directory of the model files (<models>/<model_kind>.npz)
    model_kind: str = "semantic"    # "naive" | "semantic"
    estimator: str = "model"        # "model": the GHMM; "oracle": ground truth (OracleEstimator)
    overrides: dict = field(default_factory=dict)   # {name: value} over config/arbitration.yaml
    # {name: value} over every profile's response section
    response: dict = field(default_factory=dict)

    def model_path(self) -> str:
        return os.path.join(self.models, self.model_kind + ".npz")


@dataclass(frozen=True)
class SessionJob:
    """A pool worker's job: one session of the in-process loop (datagen.loop.SessionSpec: its
    participant is the operator, its scene the configuration) and the assistance it runs with;
    `paired_k`: in the paired design, the one trial is the scene's k-th pair."""

    session: SessionSpec
    assistance: Optional[Assistance] = None
    paired_k: Optional[int] = None

    def label(self) -> list:
        """The session's name in the worker's result: operator, configuration, mode[, paired k]."""
        s = self.session
        k = [] if self.paired_k is None else [self.paired_k]
        return [s.participant, s.scene, s.arbitration_mode] + k


@dataclass(frozen=True)
class Design:
    """Which sessions an evaluation runs: every mode on the same operators, scenes and seeds."""

    operators: List[str]
    configurations: List[str]
    modes: List[str]
    trials: int                     # trials per operator and configuration
    seed: int = 4242
    paired: bool = False            # N sessions of one trial each, not one session of N trials

    def meta(self) -> dict:
        """The design as the report's meta records it (and a baseline run must match)."""
        return {"design": "paired: one trial per session" if self.paired else "sessions of trials",
                "trials_per_session": 1 if self.paired else self.trials,
                "sessions": self.trials if self.paired else 1, "seed": self.seed,
                "operators": list(self.operators)}

    def sessions(self, modes, assistance: Optional[Assistance] = None) -> List[SessionJob]:
        """The sessions of `modes`, the modes innermost (one scene's sessions run side by side):
        a cycled schedule of `trials` per operator and configuration, or, paired, session k of
        the one trial that is the scene's k-th (pick, place) pair, seeded from the session."""
        from gaze_intent_experiments.datagen.generate import profile_path, session_seed
        from teleop_sim_node.world.protocol import Schedule

        def job(op, conf, mode, seed, k=None):
            trials = (Schedule.cycled(self.trials, [conf], seed).trials if k is None
                      else paired_trials(conf, k, seed))
            spec = SessionSpec(conf, profile_path(op), trials, seed, 1.0, participant=op,
                               arbitration_mode=mode)
            return SessionJob(spec, assistance, k)

        if self.paired:
            return [job(op, conf, mode, session_seed(self.seed, op, conf) + 7919 * k, k)
                    for op in self.operators for conf in self.configurations
                    for k in range(self.trials) for mode in modes]
        return [job(op, conf, mode, session_seed(self.seed, op, conf))
                for op in self.operators for conf in self.configurations for mode in modes]


def operator_phases(task):
    """Seconds the operator spent in each phase of one task (operator/task.py Task.log), up
    to 'after'."""
    out = {}
    for (t0, ph), (t1, _) in zip(task.log, task.log[1:]):
        out[ph] = round(out.get(ph, 0.0) + (t1 - t0), 3)
    return out


class OracleEstimator:
    """Ground truth as an estimate (upper bound); reads the protocol, which the real estimator
    never does."""

    def __init__(self, protocol, p_true=0.9):
        self.protocol, self.p_true = protocol, p_true

    def on_joy(self, msg):
        return True

    def on_aoi(self, msg):
        from gaze_intent_msgs.msg import IntentEstimate
        sc = self.protocol.world.scene
        names = (["pick_%d" % i for i in range(sc.n_pick)]
                 + ["place_%d" % j for j in range(sc.n_place)])
        truth = self.protocol.intention
        probs = np.full(len(names), (1 - self.p_true) / (len(names) - 1))
        win = names.index(truth) if truth in names else -1
        if win < 0:
            probs[:] = 1.0 / len(names)
        else:
            probs[win] = self.p_true
        return IntentEstimate(header=msg.header, intent_names=names,
                              log_likelihoods=[0.0] * len(names),
                              probabilities=probs.tolist(), winner=win,
                              winner_name=truth if win >= 0 else "", confident=win >= 0,
                              confidence=float(probs[win]) if win >= 0 else 0.0,
                              model_kind="oracle", model_id="oracle")


def _loop_class():
    from gaze_intent_experiments.datagen.loop import SessionLoop

    class RecordingLoop(SessionLoop):
        """The session loop, keeping what the evaluation scores instead of writing a bag."""

        def __init__(self, *a, **kw):
            super().__init__(*a, **kw)
            self.gripper_track = []     # (t, x, y, z)
            self.arb_track = []         # (t, alpha, goal, reason)
            self.learned = None         # mode learned: imitation.assist.LearnedTarget

        def _out(self, topic, t, msg):
            if topic == "/operator/view" and self.learned is not None:
                self.learned.on_view(t, msg)
            if topic == "/world/gripper/pose":
                p = msg.pose.position
                self.gripper_track.append((t, p.x, p.y, p.z))
            elif topic == "/arbitration/state":
                self.arb_track.append((t, msg.alpha, msg.assisted_goal, msg.reason))
            if self.writer is not None:
                super()._out(topic, t, msg)

    return RecordingLoop


def arbitration_params(overrides=None):
    """Return the ArbitrationParams of config/arbitration.yaml with `overrides` ({name: value})
    applied (validated)."""
    from gaze_intent_core.arbitration.core import ArbitrationParams
    from gaze_intent_experiments.datagen.loop import node_params

    d = {k: v for k, v in node_params("arbitration").items() if k not in ("mode", "use_sim_time")}
    d.update(overrides or {})
    return ArbitrationParams.from_dict(d, where="arbitration parameters (--set)")


def parse_overrides(items):
    """Parse ['name=value', ...] into {name: value} (value a number, or comma-separated numbers
    for workspace_*)."""
    out = {}
    for it in items or []:
        name, eq, val = it.partition("=")
        if not eq or not name:
            raise ValueError("--set %r: expected NAME=VALUE" % it)
        out[name.strip()] = [x for x in val.split(",")] if "," in val else val
    arbitration_params(out)       # refuse a bad name or value before anything runs
    return out


def response_params(profile, overrides):
    """The profile's ResponseParams with `overrides` ({name: value}) applied (validated)."""
    from teleop_sim_node.operator.profile import with_overrides

    vals = {k: float(v) for k, v in overrides.items()}
    return with_overrides(profile, response=vals).response


def parse_response(items):
    """['name=value', ...] -> {name: float}, refused (ValueError) unless a valid response field."""
    from teleop_sim_node.operator.profile import ProfileError, load_profile
    from gaze_intent_experiments.datagen.generate import profile_path

    out = {}
    for it in items or []:
        name, eq, val = it.partition("=")
        if not eq or not name:
            raise ValueError("--response %r: expected NAME=VALUE" % it)
        try:
            out[name.strip()] = float(val)
        except ValueError:
            raise ValueError("--response %s: %r is not a number" % (name, val)) from None
    try:
        response_params(load_profile(profile_path("op1")), out)
    except ProfileError as exc:
        raise ValueError("--response: %s" % exc) from None
    return out


def load_baseline(path, meta_want, configurations):
    """The `off` trial records of an earlier run (DIR/trials.json), checked against this run's
    design. A paired run may take the first sessions of a larger paired baseline: paired session
    k's seed and trial depend only on the seed, the operator, the configuration and k."""
    with open(os.path.join(path, "closed_loop.json")) as f:
        meta = json.load(f)["_meta"]
    paired = str(meta_want.get("design", "")).startswith("paired")
    for k in ("design", "trials_per_session", "sessions", "seed", "operators"):
        if k == "sessions" and paired and meta.get(k, 0) >= meta_want.get(k, 0):
            continue
        if meta.get(k) != meta_want.get(k):
            raise ValueError("baseline %s: %s is %r, this run has %r"
                             % (path, k, meta.get(k), meta_want.get(k)))
    missing = sorted(set(configurations) - set(meta["configurations"]))
    if missing:
        raise ValueError("baseline %s: no configuration(s) %s" % (path, ", ".join(missing)))
    with open(os.path.join(path, "trials.json")) as f:
        recs = [r for r in json.load(f)
                if r["mode"] == "off" and r["configuration"] in configurations
                and r.get("session", 0) < meta_want["sessions"]]
    if not recs:
        raise ValueError("baseline %s: no off trials" % path)
    return recs


def paired_trials(scene, k, seed):
    """The one trial of paired session k: the k-th (pick, place) pair of the scene, cycling, its
    own seed."""
    from teleop_sim_node.world.protocol import TrialSpec
    from teleop_sim_node.world.scene import load_scene

    sc = load_scene(scene)
    pairs = [(a, b) for a in range(sc.n_pick) for b in range(sc.n_place)]
    pick, place = pairs[k % len(pairs)]
    return [TrialSpec(scene=scene, pick=pick, place=place, seed=int(seed) * 7 + 1)]


def run_session(job: SessionJob) -> dict:
    """One session through the in-process loop -> {"job": label, "trials": records, "wall_s"}."""
    from gaze_intent_nodes.estimation import EstimatorCore
    from gaze_intent_experiments.datagen.loop import node_params
    from gaze_intent_core.arbitration.core import Arbitrator

    s, a = job.session, job.assistance
    op, conf, mode = s.participant, s.scene, s.arbitration_mode
    t0 = time.monotonic()
    est = None
    if a.estimator == "model" and mode not in ("off", "learned"):
        ip = node_params("intent_estimator")
        est = EstimatorCore.from_file(a.model_path(), a.model_kind, window_s=float(ip["window_s"]),
                                      kappa=ip.get("kappa"))   # unset: the model's calibrated κ
    from dataclasses import replace
    learned = mode == "learned"      # the loop runs blend's paths; the arbitrator is replaced
    loop = _loop_class()(replace(s, arbitration_mode="blend", view_rate=VIEW_RATE_HZ)
                         if learned else s, estimator=est)
    if learned:
        loop.arbitrator, loop.learned = learned_mode(a.models, loop.world,
                                                     arbitration_params(a.overrides))
    if a.estimator == "oracle" and mode != "off":
        loop.estimator = OracleEstimator(loop.protocol)
    if a.overrides and mode not in ("off", "learned"):
        loop.arbitrator = Arbitrator(mode, arbitration_params(a.overrides))
    if a.response and mode != "off":
        loop.operator.set_response(response_params(loop.operator.profile, a.response))
    events = loop.run()
    recs = score_trials(events, np.array(loop.gripper_track), loop.arb_track)
    tasks = {task.trial_id: task for task in loop.operator.tasks}
    for r in recs:
        r.update(operator=op, configuration=conf, mode=mode)
        if job.paired_k is not None:
            r.update(session=job.paired_k, session_seed=s.seed)
        task = tasks.get(r["trial_id"])
        r.update(operator_phases_s=operator_phases(task) if task else {},
                 bumps=task.bumps if task else 0, resists=task.resists if task else 0)
    return {"job": job.label(), "trials": recs, "wall_s": round(time.monotonic() - t0, 1)}


def _run_indexed(item):
    """(index, job) -> (index, result): imap_unordered's results put back in the jobs' order."""
    k, job = item
    return k, run_session(job)


def score_trials(events, track, arb):
    """Per-trial records from the trial events, the gripper track (t, x, y, z) and the
    arbitration states."""
    arb_t = np.array([a[0] for a in arb]) if arb else np.zeros(0)
    recs, cur = [], None
    for ev in events:
        if ev.event == EV_START:
            cur = {"trial_id": int(ev.trial_id), "t_start": ev.t, "pick": int(ev.pick_target),
                   "place": int(ev.place_target), "failed_grasps": 0, "t_grasp": None,
                   "t_release": None, "grasp_attempts": 0}
        elif cur is None:
            continue
        elif ev.event == EV_ATTEMPT:
            cur["failed_grasps"] += 1
        elif ev.event == EV_GRASP and cur["t_grasp"] is None:
            cur["t_grasp"] = ev.t
            cur["grasp_attempts"] = int(ev.grasp_attempts)
        elif ev.event == EV_RELEASE and cur["t_release"] is None:
            cur["t_release"] = ev.t
        elif ev.event == EV_END:
            cur.update(success=bool(ev.success), failure=ev.failure_detail, t_end=ev.t)
            recs.append(_finish(cur, track, arb, arb_t))
            cur = None
    return recs


def _finish(c, track, arb, arb_t):
    t0, t1 = c["t_start"], c["t_release"] if c["t_release"] is not None else c["t_end"]
    m = (track[:, 0] >= t0) & (track[:, 0] <= t1) if len(track) else np.zeros(0, bool)
    seg = track[m, 1:4] if len(track) else np.zeros((0, 3))
    path = float(np.sum(np.linalg.norm(np.diff(seg, axis=0), axis=1))) if len(seg) > 1 else 0.0
    tg = c["t_grasp"]
    # assistance: time-weighted by controller samples (90 Hz)
    k0, k1 = np.searchsorted(arb_t, t0), np.searchsorted(arb_t, c["t_end"], side="right")
    n_samples, n_assist, n_wrong, alpha_sum = 0, 0, 0, 0.0
    episodes, ep = [], None
    for t, alpha, goal, reason in arb[k0:k1]:
        n_samples += 1
        truth = "pick_%d" % c["pick"] if (tg is None or t < tg) else "place_%d" % c["place"]
        assisted = alpha >= ASSISTED
        wrong = assisted and goal != truth
        if assisted:
            n_assist += 1
            alpha_sum += alpha
        if wrong:
            n_wrong += 1
            if ep is None:
                ep = {"t0": t, "goal": goal, "truth": truth, "max_alpha": alpha}
            ep["max_alpha"] = max(ep["max_alpha"], alpha)
        elif ep is not None:
            ep["duration_s"] = round(t - ep["t0"], 3)
            if assisted and goal == truth:
                ep["ended"] = "switched to the true goal"
            elif reason.startswith("user moves away"):
                ep["ended"] = "withdrawn: user disagreed"
            else:
                ep["ended"] = "withdrawn: estimate changed or vanished"
            episodes.append(ep)
            ep = None
    if ep is not None:
        ep.update(duration_s=round(c["t_end"] - ep["t0"], 3), ended="trial ended")
        episodes.append(ep)
    return {"trial_id": c["trial_id"], "pick": c["pick"], "place": c["place"],
            "success": c["success"],
            "failure": c["failure"], "failed_grasps": c["failed_grasps"],
            "repeated_attempts": (max(0, c["grasp_attempts"] - 1) if tg is not None
                                  else c["failed_grasps"]),
            "time_to_grasp_s": None if tg is None else round(tg - t0, 3),
            "time_to_place_s": round(c["t_release"] - t0,
                                     3) if c["success"] and c["t_release"] else None,
            "place_phase_s": round(c["t_release"] - tg,
                                   3) if c["success"] and c["t_release"] and tg else None,
            "path_length_m": round(path, 4), "samples": n_samples, "assisted_samples": n_assist,
            "wrong_samples": n_wrong, "alpha_sum": round(alpha_sum, 3), "wrong_episodes": episodes}


def _mean(v):
    v = [x for x in v if x is not None]
    return round(float(np.mean(v)), 4) if v else None


def summarise(recs):
    n = len(recs)
    assisted = sum(r["assisted_samples"] for r in recs)
    eps = [e for r in recs for e in r["wrong_episodes"]]
    with_ep = [r for r in recs if r["wrong_episodes"]]
    ended = {}
    for e in eps:
        ended[e["ended"]] = ended.get(e["ended"], 0) + 1
    return {
        "trials": n,
        "success_rate": _mean([float(r["success"]) for r in recs]),
        "failed_grasps_per_trial": _mean([r["failed_grasps"] for r in recs]),
        "repeated_attempts_per_trial": _mean([r["repeated_attempts"] for r in recs]),
        "time_to_grasp_s": _mean([r["time_to_grasp_s"] for r in recs]),
        "time_to_place_s": _mean([r["time_to_place_s"] for r in recs]),
        "place_phase_s": _mean([r["place_phase_s"] for r in recs]),
        "path_length_m": _mean([r["path_length_m"] for r in recs]),
        "wrong_goal_assist_rate": round(sum(r["wrong_samples"] for r in recs) / assisted,
                                        4) if assisted else 0.0,
        "wrong_goal_episodes_per_trial": round(len(eps) / n, 4) if n else None,
        "wrong_goal_recovery": ended,
        "wrong_goal_mean_duration_s": _mean([e["duration_s"] for e in eps]),
        "success_rate_after_wrong_goal": _mean([float(r["success"]) for r in with_ep]),
        "mean_alpha_assisted": round(sum(r["alpha_sum"] for r in recs) / assisted,
                                     4) if assisted else 0.0,
        "assisted_time_share": round(assisted / max(1, sum(r["samples"] for r in recs)), 4),
        "bumps_per_trial": _mean([r.get("bumps", 0) for r in recs]),
        "resists_per_trial": _mean([r.get("resists", 0) for r in recs]),
        "operator_phases_s": {ph: round(sum(r.get("operator_phases_s",
                                                  {}).get(ph, 0.0) for r in recs) / n, 3)
                              for ph in PHASES} if n else {},
        "failures": sorted({r["failure"] for r in recs if not r["success"]}),
    }


def paired_delta(recs, mode, base="off"):
    """Paired difference of the time to place, mode - base, over the paired sessions
    successful in both:
    {"n", "mean_s", "se_s", "rel"} (rel: mean / base mean over the same sessions), or None."""
    by = {}
    for r in recs:
        if "session" in r and r["time_to_place_s"] is not None:
            by.setdefault((r["operator"], r["configuration"], r["session"]),
                          {})[r["mode"]] = r["time_to_place_s"]
    pairs = [(v[mode], v[base]) for v in by.values() if mode in v and base in v]
    if len(pairs) < 2:
        return None
    d = np.array([a - b for a, b in pairs])
    ref = float(np.mean([b for _, b in pairs]))
    return {"n": len(d), "mean_s": round(float(d.mean()), 4),
            "se_s": round(float(d.std(ddof=1) / np.sqrt(len(d))), 4),
            "rel": round(float(d.mean()) / ref, 4)}


GOAL = "time to place >= 30 % shorter (paired), failed grasps <= half, success no lower (issue 19)"


def goal_met(s, base):
    """Whether a mode's summary meets GOAL against the off summary (None: cannot be told)."""
    pd = s.get("time_to_place_paired_vs_off")
    if pd is None or base is None or s["success_rate"] is None:
        return None
    fg_ok = s["failed_grasps_per_trial"] <= 0.5 * base["failed_grasps_per_trial"] if \
        base["failed_grasps_per_trial"] else s["failed_grasps_per_trial"] == 0
    return bool(pd["rel"] <= -0.30 and fg_ok and s["success_rate"] >= base["success_rate"])


def _fmt(v, f="%.2f"):
    return "-" if v is None else f % v


def headline(result):
    """The README's table: per configuration and mode, then over all configurations ("all"),
    the issue's measures against off."""
    lines = ["| configuration | mode | trials | success | failed grasps / trial | time to grasp s "
             "| "
             "time to place s | paired time to place vs off | wrong-goal pulls / trial | "
             "recovery s | push-backs / trial | goal |", "|---" * 12 + "|"]
    confs = sorted({c for m in result.values() for c in m if c != "all"})
    if any("all" in m for m in result.values()):
        confs.append("all")
    for conf in confs:
        base = result.get("off", {}).get(conf)
        for mode, by_conf in result.items():
            st = by_conf.get(conf)
            if st is None:
                continue
            fg = _fmt(st["failed_grasps_per_trial"])
            if mode != "off" and base and base["failed_grasps_per_trial"]:
                ratio = st["failed_grasps_per_trial"] / base["failed_grasps_per_trial"]
                fg += " (x%.2f)" % ratio
            pd = st.get("time_to_place_paired_vs_off")
            rel_se = (100 * abs(pd["rel"]) * pd["se_s"] / abs(pd["mean_s"])
                      if pd and pd["mean_s"] else 0.0)
            pds = "-" if not pd else "%+.1f ± %.1f %% (n %d)" % (100 * pd["rel"], rel_se, pd["n"])
            ok = goal_met(st, base) if mode != "off" else None
            lines.append("| %s | %s | %d | %s | %s | %s | %s | %s | %s | %s | %s | %s |" % (
                conf, mode, st["trials"], _fmt(st["success_rate"]), fg,
                _fmt(st["time_to_grasp_s"]),
                _fmt(st["time_to_place_s"]), pds, _fmt(st["wrong_goal_episodes_per_trial"]),
                _fmt(st["wrong_goal_mean_duration_s"]), _fmt(st.get("resists_per_trial")),
                "-" if ok is None else ("met" if ok else "not met")))
    return lines


def tables(result, header):
    lines = [header, "", "Goal: %s." % GOAL, ""] + headline(result) + [""]
    cols = [("success_rate", "success", "%.2f"), ("failed_grasps_per_trial",
                                                  "failed grasps/trial", "%.2f"),
            ("repeated_attempts_per_trial", "repeated/trial",
             "%.2f"), ("time_to_grasp_s", "t grasp [s]", "%.2f"),
            ("time_to_place_s", "t place [s]", "%.2f"), ("place_phase_s", "grasp->place [s]",
                                                         "%.2f"),
            ("path_length_m", "path [m]", "%.3f"), ("wrong_goal_assist_rate", "wrong-goal share",
                                                    "%.3f"),
            ("wrong_goal_episodes_per_trial", "wrong episodes/trial", "%.2f"),
            ("success_rate_after_wrong_goal", "success after wrong", "%.2f"),
            ("assisted_time_share", "assisted time", "%.2f"), ("mean_alpha_assisted",
                                                               "mean alpha", "%.2f")]
    configs = sorted({c for m in result.values() for c in m})
    for conf in configs:
        lines += ["### %s" % conf, "",
                  "| mode | trials | " + " | ".join(c[1] for c in cols) + " |",
                  "|---|---|" + "---|" * len(cols)]
        for mode, by_conf in result.items():
            s = by_conf.get(conf)
            if s is None:
                continue
            vals = ["-" if s.get(k) is None else f % s[k] for k, _, f in cols]
            lines.append("| %s | %d | %s |" % (mode, s["trials"], " | ".join(vals)))
        base = result.get("off", {}).get(conf)
        for mode in result:
            s = result[mode].get(conf)
            if mode == "off" or s is None or base is None:
                continue
            fg = "n/a" if not base["failed_grasps_per_trial"] else "%.2f" % (
                s["failed_grasps_per_trial"] / base["failed_grasps_per_trial"])
            tp = "n/a"
            if base["time_to_place_s"] and s["time_to_place_s"]:
                tp = "%+.1f %%" % (100 * (s["time_to_place_s"] / base["time_to_place_s"] - 1))
            lines.append("")
            lines.append("%s vs off: failed grasps x %s, time to place %s, success %+.2f; "
                         "wrong-goal recovery: %s"
                         % (mode, fg, tp, (s["success_rate"] or 0) - (base["success_rate"] or 0),
                            json.dumps(s["wrong_goal_recovery"])))
            pd = s.get("time_to_place_paired_vs_off")
            if pd:
                lines.append("")
                lines.append("%s vs off, paired trial by trial (%d trials successful in both): "
                             "time to place "
                             "%+.2f s +- %.2f s (standard error), %+.1f %% +- %.1f %%"
                             % (mode, pd["n"], pd["mean_s"], pd["se_s"], 100 * pd["rel"],
                                100 * pd["rel"] * pd["se_s"] / pd["mean_s"]
                                if pd["mean_s"] else 0.0))
        lines.append("")
        rows = [(mode, by_conf[conf]) for mode,
                by_conf in result.items() if by_conf.get(conf, {}).get(
            "operator_phases_s")]
        if rows:
            lines += ["Where the time goes (the operator's own phases, mean s per trial; bumps it "
                      "reacted to):", "",
                      "| mode | " + " | ".join(PHASES) + " | bumps/trial |",
                      "|---|" + "---|" * (len(PHASES) + 1)]
            for mode, st in rows:
                phases = " | ".join("%.2f" % st["operator_phases_s"][ph] for ph in PHASES)
                lines.append("| %s | %s | %.2f |" % (mode, phases, st["bumps_per_trial"] or 0))
            lines.append("")
    return "\n".join(lines)


def evaluate(design: Design, assistance: Assistance, report: str, out_root: str, jobs: int = 2,
             baseline: Optional[str] = None):
    """Run the design's sessions (`off` from `baseline`'s trials.json if given).

    Writes out_root/report/closed_loop.{json,md} and trials.json; returns
    ({mode: {configuration: summary}}, the report directory).
    """
    configurations = list(design.configurations)
    base_recs = load_baseline(baseline, design.meta(), configurations) if baseline else []
    run_modes = [m for m in design.modes if not (baseline and m == "off")]
    todo = design.sessions(run_modes, assistance)
    if assistance.estimator == "model" and not os.path.isfile(assistance.model_path()):
        raise FileNotFoundError("model file %s missing (make train BAGS=... MODELS=%s)"
                                % (assistance.model_path(), assistance.models))
    t0 = time.monotonic()
    results = [None] * len(todo)
    ctx = mp.get_context("spawn")
    with Progress(len(todo), "closed-loop",
                  unit="session") as bar, ctx.Pool(max(1, int(jobs))) as pool:
        for k, res in pool.imap_unordered(_run_indexed, enumerate(todo)):
            results[k] = res
            ok = sum(r["success"] for r in res["trials"])
            bar.update(1, "%s %s %s %s%d trials, %d ok, %.0f s wall" % (
                *res["job"][:3], "session %d: " % res["job"][3] if design.paired else "",
                len(res["trials"]), ok, res["wall_s"]))
    recs = [r for res in results for r in res["trials"]] + base_recs
    out = summarise_modes(recs, design.modes, configurations, design.paired)
    d = os.path.join(out_root, report)
    os.makedirs(d, exist_ok=True)
    meta = dict(design.meta(), configurations=configurations, model_kind=assistance.model_kind,
                models=assistance.models, estimator=assistance.estimator,
                arbitration_overrides=dict(assistance.overrides),
                response_overrides=dict(assistance.response), off_from=baseline,
                wall_s=round(time.monotonic() - t0, 1))
    with open(os.path.join(d, "closed_loop.json"), "w") as f:
        json.dump(dict(out, _meta=meta), f, indent=2)
    with open(os.path.join(d, "trials.json"), "w") as f:
        json.dump(sorted(recs, key=lambda r: (r["mode"], r["operator"], r["configuration"],
                                              r.get("session", 0),
                                              r["trial_id"])), f, indent=1)
    header = ("# Closed-loop evaluation: %s\n\nOperators %s, %d trials per operator and "
              "configuration%s, seed %d, estimator %s (%s), same schedules and seeds in every "
              "mode. Times are means over the trials that reached the event (time to place: "
              "successful trials, from the cue)."
              % (report, ", ".join(design.operators), design.trials,
                 " (paired design: one session per trial)" if design.paired else "", design.seed,
                 assistance.estimator,
                 assistance.model_kind if assistance.estimator == "model" else "ground truth"))
    with open(os.path.join(d, "closed_loop.md"), "w") as f:
        f.write(tables(out, header))
    return out, d


def parse_sweep(item):
    """'NAME=V1,V2,...' or 'response.NAME=...' -> (kind, name, [values]), each value validated."""
    name, eq, vals = (item or "").partition("=")
    values = [v for v in vals.split(",") if v.strip()]
    if not eq or not name or len(values) < 2:
        raise ValueError("--sweep %r: expected NAME=V1,V2[,...] (two values or more)" % item)
    if name.startswith("response."):
        name = name[len("response."):]
        return "response", name, [parse_response(["%s=%s" % (name, v)])[name] for v in values]
    for v in values:
        parse_overrides(["%s=%s" % (name, v)])
    return "arbitration", name, values


def sweep(design: Design, assistance: Assistance, report: str, out_root: str, kind: str, name: str,
          values: list, jobs: int = 2, baseline: Optional[str] = None):
    """One evaluation per value of an arbitration (kind "arbitration") or response parameter, all
    against the same off trials; writes report/sweep_<name>.{json,md,png}, returns the rows."""
    from dataclasses import replace

    rows, base = [], baseline
    for v in values:
        if kind == "response":
            a = replace(assistance, response=dict(assistance.response, **{name: v}))
        else:
            a = replace(assistance, overrides=dict(assistance.overrides, **{name: v}))
        out, d = evaluate(design, a, os.path.join(report, "sweep_" + name, str(v)), out_root,
                          jobs=jobs,
                          baseline=base)
        if base is None and "off" in design.modes:
            base = d
        for mode, by_conf in out.items():
            off = out.get("off", {})
            for conf, st in by_conf.items():
                if mode == "off":
                    continue
                pd = st.get("time_to_place_paired_vs_off") or {}
                b = off.get(conf) or {}
                rows.append({"value": v, "mode": mode, "configuration": conf,
                             "time_saved": None if not pd else round(-pd["rel"], 4),
                             "time_saved_se": None if not pd or not pd["mean_s"] else round(
                                 abs(pd["rel"] * pd["se_s"] / pd["mean_s"]), 4),
                             "failed_grasps_ratio": (
                                 None if not b.get("failed_grasps_per_trial") else round(
                                     st["failed_grasps_per_trial"]
                                     / b["failed_grasps_per_trial"], 3)),
                             "success": st["success_rate"], "success_off": b.get("success_rate"),
                             "wrong_goal_pulls_per_trial": st["wrong_goal_episodes_per_trial"],
                             "wrong_goal_recovery_s": st["wrong_goal_mean_duration_s"],
                             "wrong_goal_assist_rate": st["wrong_goal_assist_rate"],
                             "resists_per_trial": st.get("resists_per_trial"),
                             "goal_met": goal_met(st, b or None)})
    d = os.path.join(out_root, report)
    os.makedirs(d, exist_ok=True)
    stem = os.path.join(d, "sweep_" + name)
    with open(stem + ".json", "w") as f:
        json.dump({"parameter": name, "kind": kind, "values": values, "design": design.meta(),
                   "rows": rows}, f, indent=1)
    lines = ["# Sweep of %s (%s): paired against off" % (name, kind), "", "Goal: %s." % GOAL, "",
             "| %s | mode | configuration | time saved | failed grasps vs off | success (off) | "
             "wrong-goal pulls / trial | recovery s | push-backs / trial | goal |" % name,
             "|---" * 10 + "|"]
    for r in rows:
        ts = "-" if r["time_saved"] is None else "%.1f ± %.1f %%" % (
            100 * r["time_saved"], 100 * (r["time_saved_se"] or 0))
        lines.append("| %s | %s | %s | %s | %s | %s (%s) | %s | %s | %s | %s |" % (
            r["value"], r["mode"], r["configuration"], ts, _fmt(r["failed_grasps_ratio"], "x%.2f"),
            _fmt(r["success"]), _fmt(r["success_off"]), _fmt(r["wrong_goal_pulls_per_trial"]),
            _fmt(r["wrong_goal_recovery_s"]), _fmt(r["resists_per_trial"]),
            "-" if r["goal_met"] is None else ("met" if r["goal_met"] else "not met")))
    with open(stem + ".md", "w") as f:
        f.write("\n".join(lines) + "\n")
    tradeoff_png(rows, name, stem + ".png")
    return rows


def tradeoff_png(rows, name, path):
    """Draw time saved (y) against wrong-goal pulls per trial (x) into the PNG `path`: one line
    per mode and configuration, each point labelled with the parameter's value and its standard
    error as a vertical bar; the goal's 30 % dashed."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    pts = [r for r in rows
           if r["time_saved"] is not None and r["wrong_goal_pulls_per_trial"] is not None]
    fig, ax = plt.subplots(figsize=(6.4, 4.4), dpi=110)
    ax.axhline(30.0, color="grey", linestyle="--", linewidth=1)
    ax.text(0.99, 30.0, "goal: 30 %", color="grey", ha="right", va="bottom",
            transform=ax.get_yaxis_transform())
    ax.axhline(0.0, color="black", linewidth=0.5)
    for key in sorted({(r["mode"], r["configuration"]) for r in pts}):
        ser = [r for r in pts if (r["mode"], r["configuration"]) == key]
        x = [r["wrong_goal_pulls_per_trial"] for r in ser]
        y = [100 * r["time_saved"] for r in ser]
        err = [100 * (r["time_saved_se"] or 0.0) for r in ser]
        style = "-o" if key[1] == "all" else ":o"
        line = ax.errorbar(x, y, yerr=err, fmt=style, capsize=3, label="%s, %s" % key)
        for r, xv, yv in zip(ser, x, y):
            ax.annotate(str(r["value"]), (xv, yv), textcoords="offset points", xytext=(4, 4),
                        color=line[0].get_color(), fontsize=8)
    ax.set_xlabel("wrong-goal pulls per trial")
    ax.set_ylabel("time to place saved, % (paired, ± s.e.)")
    ax.set_title("trade-off over " + name)
    if pts:
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def summarise_modes(recs, modes, configurations, paired):
    """{mode: {configuration or "all": summary}} of the trials (paired: + the paired delta)."""
    out = {}
    for mode in modes:
        out[mode] = {}
        for conf in list(configurations) + ["all"]:
            sel = [r for r in recs
                   if r["mode"] == mode and (conf == "all" or r["configuration"] == conf)]
            if sel:
                out[mode][conf] = summarise(sel)
                if paired and mode != "off" and "off" in modes:
                    out[mode][conf]["time_to_place_paired_vs_off"] = paired_delta(
                        [r for r in recs if conf == "all" or r["configuration"] == conf], mode)
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description="Closed-loop evaluation of the arbitration modes.")
    ap.add_argument("--models", default=os.path.join(REPO, "models"))
    ap.add_argument("--report", required=True, help="reports/<report>/closed_loop.{json,md}")
    ap.add_argument("--operators", nargs="+", default=["op3", "op4"])
    ap.add_argument("--configurations", nargs="+", default=["lined_up", "triangle"])
    ap.add_argument("--modes", nargs="+", default=["off", "blend", "expected"])
    ap.add_argument("--trials", type=int, default=12, help="trials per operator and configuration")
    ap.add_argument("--seed", type=int, default=4242)
    ap.add_argument("--model-kind", default="semantic", choices=["naive", "semantic"])
    ap.add_argument("--estimator", default="model", choices=["model", "oracle"])
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--out", default=os.path.join(REPO, "reports"))
    ap.add_argument("--paired", action="store_true",
                    help="one session per trial (the modes compared trial by trial; see the "
                    "module docstring)")
    ap.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                    help="override an arbitration parameter for the assisted modes (repeatable)")
    ap.add_argument("--response", action="append", default=[], metavar="NAME=VALUE",
                    help="override a field of every operator's response model in the assisted "
                    "modes (repeatable)")
    ap.add_argument("--sweep", metavar="[response.]NAME=V1,V2,...",
                    help="one run per value of an arbitration or response parameter, against "
                    "one off run")
    ap.add_argument("--baseline", metavar="DIR",
                    help="take the off trials from DIR/trials.json (an earlier run of the same "
                    "design)")
    a = ap.parse_args(argv)
    from gaze_intent_core.arbitration.core import MODES
    bad = [m for m in a.modes if m not in MODES + ("learned",)]
    if bad:
        print("closed_loop: unknown mode(s) %s (one of %s)" % (", ".join(bad), ", ".join(MODES)),
              file=sys.stderr)
        return 2
    try:
        overrides = parse_overrides(a.set)
        design = Design(a.operators, a.configurations, a.modes, a.trials, a.seed, a.paired)
        assistance = Assistance(a.models, a.model_kind, a.estimator, overrides,
                                parse_response(a.response))
        if a.sweep:
            kind, name, values = parse_sweep(a.sweep)
            sweep(design, assistance, a.report, a.out, kind, name, values, jobs=a.jobs,
                  baseline=a.baseline)
            with open(os.path.join(a.out, a.report, "sweep_%s.md" % name)) as f:
                print(f.read())
            return 0
        out, d = evaluate(design, assistance, a.report, a.out, jobs=a.jobs, baseline=a.baseline)
    except (FileNotFoundError, ValueError) as exc:
        print("closed_loop: %s" % exc, file=sys.stderr)
        return 2
    with open(os.path.join(d, "closed_loop.md")) as f:
        print(f.read())
    return 0


if __name__ == "__main__":
    sys.exit(main())
