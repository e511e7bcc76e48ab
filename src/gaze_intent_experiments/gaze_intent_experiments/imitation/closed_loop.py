"""Closed-loop evaluation of the learnt policies in PyBullet: the policy alone drives the
gripper through the world's trial protocol (a driver: it runs the world, unlike the rest of
this package).

    python -m gaze_intent_experiments.imitation.closed_loop [--models models/imitation]
        [--policies DIR] [--seeds 0,1,2,3]
        [--trials 9] [--conditions train,distractor,removed] [--kinds gaze_policy,image_policy]
        [--report reports/imitation] [--jobs 2]

Conditions (the seed's): `train` the lined-up training scene; `distractor` the same with a
fourth cylinder at the table centre in a colour no training trial had (never a target);
`removed` the lined-up scene without its middle cylinder. Per trial: rest and fixation
are the world's protocol with the TCP commanded to the rest pose (what the operator does
before the cue, not the policy's task); from the cue to the outcome the policy drives:
every replan_s of its config the view is rendered and JPEG-coded as recorded, the MDN
predicts the gaze, the policy gives its output, and imitation.control.Follower turns it
into the command at every physics step. Outcome and failure reason from /world/trial's
TRIAL_END.
"""
import argparse
import json
import math
import multiprocessing as mp
import os
import sys
import time

import numpy as np

from gaze_intent_core.imitation.runtime import PolicyDriver

from .choices import parse_choices
from .train_mdn import REPO

DISTRACTOR_RGBA = (0.95, 0.55, 0.85, 1.0)        # pink: not in any training palette
CONDITIONS = {"train": "lined_up", "distractor": "lined_up_distractor",
              "removed": "lined_up_minus_one"}
TARGETS = 3            # pick targets of the lined-up scene (the distractor is none)
FAILURES = {0: "none", 1: "toppled", 2: "dropped", 3: "fell off table", 4: "no grasp (timeout)",
            5: "place timeout", 6: "misplaced", 7: "wrong object", 8: "aborted",
            9: "too many attempts"}
EVENT_REST, EVENT_TRIAL_START, EVENT_TRIAL_END = 0, 2, 6


def schedule(condition, n, seed):
    """The n trials of a condition, the targets cycling over the pick/place pairs it has."""
    from teleop_sim_node.world.protocol import TrialSpec
    from teleop_sim_node.world.scene import load_scene

    scene = load_scene(CONDITIONS[condition])
    picks = min(TARGETS, scene.n_pick)
    pairs = [(a, b) for a in range(picks) for b in range(scene.n_place)]
    rng = np.random.default_rng(seed)
    order = rng.permutation(len(pairs))
    return [TrialSpec(CONDITIONS[condition], *pairs[order[k % len(pairs)]],
                      seed=int(rng.integers(1, 2**31)))
            for k in range(n)]


def run_trials(driver, condition, n, seed, max_sim_s=None, log=None):
    """Run n trials of `condition`; a list of outcome dicts (success, failure_reason, detail, ...,
    and where the first grasp press was: its horizontal distance to the target cylinder's axis
    and the nearest cylinder then)."""
    from teleop_sim_node.world.protocol import ProtocolConfig, Schedule, TrialProtocol
    from teleop_sim_node.world.scene import load_scene
    from teleop_sim_node.world.view import OperatorView, decode_jpeg

    from gaze_intent_core.imitation.control import Follower

    specs = schedule(condition, n, seed)
    world = _world(load_scene(CONDITIONS[condition]), seed)
    protocol = TrialProtocol(world, Schedule(specs), ProtocolConfig(rest_s=0.5), seed=seed)
    cfg = driver.policy.cfg
    view = OperatorView(world, cfg.width, cfg.height)
    sc = world.scene
    rest, orn = np.asarray(sc.rest_position, float), np.asarray(sc.rest_orientation, float)
    follow = Follower(cfg, rest, sc.workspace_min, sc.workspace_max)
    driving, next_act, out, trial = False, 0.0, [], {}
    dt = world.time_step
    try:
        while not protocol.finished and (max_sim_s is None or world.time < max_sim_s):
            if driving:
                if world.time + 1e-9 >= next_act:
                    st = world.state()
                    _track(trial, st, follow.grasp)
                    _, jpeg = view.frame()
                    motion, logit, _ = driver.act(decode_jpeg(jpeg), st.tcp_position,
                                                  st.grasp_command)
                    follow.plan(world.time, st.tcp_position, motion, logit)
                    next_act += cfg.replan_s
                cmd, grasp = follow.command(world.time, dt)
                world.set_command(cmd, orn, grasp)
            else:
                world.set_command(rest, orn, False)
            world.step(dt)
            for ev in protocol.update(world.state()):
                if ev.event == EVENT_REST and condition == "distractor":
                    cols = world.colors.copy()
                    cols[TARGETS:] = DISTRACTOR_RGBA
                    world.set_colors(cols)
                elif ev.event == EVENT_TRIAL_START:
                    driving, next_act = True, world.time
                    follow.reset(rest)
                    trial = {"pick": int(ev.pick_target), "path": 0.0, "last": None}
                elif ev.event == EVENT_TRIAL_END:
                    driving = False
                    out.append(_outcome(condition, seed, ev, trial))
                    if log:
                        log(out[-1])
    finally:
        world.close()
    return out


def _track(trial, st, grasp):
    """The TCP's path and, at the first press, where the TCP was relative to the cylinders."""
    if trial.get("last") is not None:
        trial["path"] += float(np.linalg.norm(st.tcp_position - trial["last"]))
    trial["last"] = st.tcp_position
    if grasp and "press_dist_m" not in trial:
        d = np.linalg.norm(st.cylinder_positions[:, :2] - st.tcp_position[:2], axis=1)
        trial["press_dist_m"] = round(float(d[trial["pick"]]), 3)
        trial["press_nearest"] = int(np.argmin(d))


def _outcome(condition, seed, ev, trial):
    return {"condition": condition, "seed": seed, "trial": int(ev.trial_id),
            "pick": int(ev.pick_target), "place": int(ev.place_target),
            "success": bool(ev.success), "failure_reason": int(ev.failure_reason),
            "failure": FAILURES.get(int(ev.failure_reason), str(ev.failure_reason)),
            "detail": ev.failure_detail, "attempts": int(ev.grasp_attempts),
            "tcp_path_m": round(trial.get("path", 0.0), 3),
            "press_dist_m": trial.get("press_dist_m"), "press_nearest": trial.get("press_nearest")}


def _world(scene, seed):
    from teleop_sim_node.world.sim import GripperWorld

    from ..datagen.loop import node_params
    wp = node_params("gripper_world")          # the world node's own physics parameters
    return GripperWorld(scene, float(wp["time_step"]), int(wp["substeps"]), seed=seed)


def _job(args):
    models, policies, kind, condition, seed, trials, threads = args
    import torch

    from gaze_intent_core.imitation import modelfile
    torch.set_num_threads(threads)
    mdn, _ = modelfile.load(os.path.join(models, "gaze_mdn.npz"), kind="mdn")
    pol, _ = modelfile.load(os.path.join(policies, "%s_s%d.npz" % (kind, seed)), kind=kind)
    t0 = time.monotonic()
    res = run_trials(PolicyDriver(mdn, pol), condition, trials, 1000 + seed,
                     log=lambda r: print("  trial %s" % json.dumps(r), flush=True))
    for r in res:
        r["kind"] = kind
    return {"kind": kind, "condition": condition, "seed": seed, "trials": res,
            "wall_s": time.monotonic() - t0}


def summarise(results):
    """{kind: {condition: {"success", "sem", "seeds", "trials", "failures", "press"}}}: success
    over the training seeds' rates, the standard error across seeds (the seed's protocol)."""
    out = {}
    for r in results:
        out.setdefault(r["kind"], {}).setdefault(r["condition"], []).append(r)
    table = {}
    for kind, conds in out.items():
        for cond, runs in conds.items():
            trials = [t for run in runs for t in run["trials"]]
            rates = [np.mean([t["success"] for t in run["trials"]]) for run in runs
                     if run["trials"]]
            fails = {}
            for t in trials:
                if not t["success"]:
                    fails[t["failure"]] = fails.get(t["failure"], 0) + 1
            presses = [t for t in trials if t.get("press_dist_m") is not None]
            press = {"pressed": len(presses),
                     "on_target": sum(t["press_nearest"] == t["pick"] for t in presses),
                     "median_dist_m": float(np.median([t["press_dist_m"] for t in presses]))
                     if presses else None}
            sem = float(np.std(rates, ddof=1) / math.sqrt(len(rates))) if len(rates) > 1 \
                else float("nan")
            table.setdefault(kind, {})[cond] = {
                "success": float(np.mean(rates)) if rates else float("nan"), "sem": sem,
                "seeds": len(rates), "trials": len(trials), "failures": fails, "press": press}
    return table


def table_md(table, conditions):
    """The table of success +- s.e. per policy and condition, the failures and the presses."""
    lines = ["| policy | " + " | ".join(conditions) + " |", "|---" * (len(conditions) + 1) + "|"]
    for kind, conds in table.items():
        cells = []
        for c in conditions:
            r = conds.get(c)
            cells.append("-" if r is None else "%.1f ± %.1f %% (%d seeds, %d trials)" % (
                100 * r["success"], 100 * r["sem"], r["seeds"], r["trials"]))
        lines.append("| %s | " % kind + " | ".join(cells) + " |")
    lines += ["", "Failure reasons (trials):", ""]
    for kind, conds in table.items():
        for c in conditions:
            if c in conds and conds[c]["failures"]:
                fails = sorted(conds[c]["failures"].items())
                lines.append("- %s, %s: %s" % (kind, c, ", ".join("%s %d" % kv for kv in fails)))
    lines += ["", "First grasp press (trials with one; nearest cylinder = the target; median "
              "horizontal distance of the TCP to the target's axis):", ""]
    for kind, conds in table.items():
        for c in conditions:
            pr = conds.get(c, {}).get("press")
            if pr:
                med = "-" if pr["median_dist_m"] is None else "%.3f m" % pr["median_dist_m"]
                lines.append("- %s, %s: pressed %d, at the target %d, median %s"
                             % (kind, c, pr["pressed"], pr["on_target"], med))
    return "\n".join(lines)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--models", default=os.path.join(REPO, "models", "imitation"),
                    help="the folder of gaze_mdn.npz")
    ap.add_argument("--policies", default=None,
                    help="the folder of <kind>_s<seed>.npz (default: --models)")
    ap.add_argument("--report", default=os.path.join(REPO, "reports", "imitation"))
    ap.add_argument("--seeds", default="0,1,2,3")
    ap.add_argument("--trials", type=int, default=9)
    ap.add_argument("--conditions", default="train,distractor,removed")
    ap.add_argument("--kinds", default="gaze_policy,image_policy")
    ap.add_argument("--jobs", type=int, default=2)
    a = ap.parse_args(argv)
    try:
        conditions = parse_choices(a.conditions, CONDITIONS, "condition")
        kinds = parse_choices(a.kinds, ("gaze_policy", "image_policy"), "kind")
    except ValueError as exc:
        print("closed_loop: %s" % exc, file=sys.stderr)
        return 2
    jobs = [(a.models, a.policies or a.models, k, c, int(s), a.trials, 1)
            for s in a.seeds.split(",") for k in kinds for c in conditions]
    t0 = time.monotonic()
    results = []
    os.makedirs(a.report, exist_ok=True)
    with mp.get_context("spawn").Pool(max(1, a.jobs)) as pool:
        for r in pool.imap_unordered(_job, jobs):
            results.append(r)
            ok = sum(t["success"] for t in r["trials"])
            print("[%6.1f s] %-13s %-10s seed %d: %d/%d successful (%.0f s)" % (
                time.monotonic() - t0, r["kind"], r["condition"], r["seed"], ok,
                len(r["trials"]), r["wall_s"]), flush=True)
            # after every job: a partial run counts
            md = write_report(a.report, results, conditions, len(jobs))
    print(md)
    return 0


def write_report(report, results, conditions, n_jobs):
    """closed_loop.json (every trial) and closed_loop.md (the table) in `report`."""
    table = summarise(results)
    with open(os.path.join(report, "closed_loop.json"), "w") as f:
        json.dump({"table": table, "jobs_done": len(results), "jobs": n_jobs, "runs": results}, f,
                  indent=1)
    md = table_md(table, conditions) + "\n\n%d of %d (policy, condition, seed) runs done.\n" % (
        len(results), n_jobs)
    with open(os.path.join(report, "closed_loop.md"), "w") as f:
        f.write("# Closed loop: the policy alone drives the gripper (seed 000's conditions)\n\n"
                + md)
    return md


if __name__ == "__main__":
    sys.exit(main())
