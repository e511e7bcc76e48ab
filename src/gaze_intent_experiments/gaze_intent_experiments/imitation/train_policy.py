"""Behaviour cloning of the gaze-cropped policy and of the whole-image baseline on the
successful trials of the training operators.

    python -m gaze_intent_experiments.imitation.train_policy --bags DIR[,DIR...]
        [--mdn models/imitation/gaze_mdn.npz] [--models models/imitation] [--seeds 0,1,2,3]
        [--epochs 20] [--train op1,op2] [--scenes lined_up] [--action keypose]
        [--head grid] [--components 5] [--kinds gaze_policy,image_policy]

Samples: every image of the pick and place phases of a successful trial. Targets, per
`--action` (imitation.policy): the commanded TCP velocity over the next
data.POLICY_HORIZON_S and the commanded grasp then (velocity); the commanded positions
over the next data.FUTURE_STEPS steps (chunk); the commanded position and grasp at the next
change of the grasp (keypose), read out by `--head` (imitation.policy: regress, mdn, grid);
positions in the world frame. The MDN's gaze
points and the policies' inputs (the crops, the downscaled view) are computed once,
without gradients, before training: the policy's loss never reaches the MDN, and the
images are decoded a batch at a time (only the small inputs are kept). One model file per
policy kind and training seed, `<kind>_s<seed>.npz` in --models.
"""
import argparse
import os
import sys
import time

import numpy as np
import torch
from torch.nn import functional as F

from gaze_intent_core.imitation import modelfile
from gaze_intent_core.imitation.policy import (HEADS, POS_SCALE, VEL_SCALE, GazePolicy,
                                               ImagePolicy, PolicyConfig, gaze_points, head_loss,
                                               init_head, policy_inputs)

from .choices import parse_choices
from .data import FUTURE_STEPS, POLICY_HORIZON_S, decode_batch, read_sessions
from .train_mdn import REPO, seeded
from ..progress import Progress

KINDS = {"gaze_policy": (GazePolicy, 2), "image_policy": (ImagePolicy, 1)}
# the control period of each action (the closed loop and the node run the policy at it)
REPLAN_S = {"velocity": 0.1, "chunk": 0.5, "keypose": 0.1}


def bc_samples(sessions):
    """The pick / place images of the successful trials."""
    out = []
    for s in sessions:
        ok = {k for k, ev in s.trials.items() if ev.success}
        out += [x for x in s.samples if x.trial_id in ok and x.phase in ("pick", "place")]
    return out


def proprio(x):
    return np.concatenate([x.tcp, [1.0 if x.grasp else 0.0]])


def config_for(action: str, kind: str, width: int, height: int, head: str = "regress",
               components: int = 1) -> PolicyConfig:
    """The policy config of an action, kind and head at the view's size (the seed's 40 / 256
    crop)."""
    crop = max(8, round(40 / 256 * width))
    return PolicyConfig(width=width, height=height, crop=crop, views=KINDS[kind][1], action=action,
                        chunk=FUTURE_STEPS if action == "chunk" else 1, step_s=POLICY_HORIZON_S,
                        replan_s=REPLAN_S[action], head=head,
                        components=components if head == "mdn" else 1)


def targets(action, samples):
    """(motion (N, 3 * chunk) float32, grasp (N,) float32, keep (N,) bool) of the samples."""
    if action == "velocity":
        m = np.stack([(s.next_command - s.command) / POLICY_HORIZON_S / VEL_SCALE
                      for s in samples])
        g = [s.next_grasp for s in samples]
    elif action == "chunk":
        m = (np.stack([s.future for s in samples]) / POS_SCALE).reshape(len(samples), -1)
        g = [s.next_grasp for s in samples]
    else:
        m = np.stack([s.keypose for s in samples]) / POS_SCALE
        g = [s.keypose_grasp for s in samples]
    keep = np.isfinite(m).all(axis=1)
    return m.astype(np.float32), np.asarray(g, np.float32), keep


def precompute(mdn, cfgs, samples, batch=64, log=print):
    """Per config: the inputs (views uint8, centres, proprio) of every sample, decoding the images
    a batch at a time; the MDN's gaze points without gradients."""
    out = {k: ([], [], []) for k in cfgs}
    bar = Progress(total=len(samples), desc="policy inputs", unit="image", min_step=0.1)
    with bar:
        for b0 in range(0, len(samples), batch):
            part = samples[b0:b0 + batch]
            imgs = decode_batch(part)
            gaze = gaze_points(mdn, imgs)
            for k, cfg in cfgs.items():
                for i, s in enumerate(part):
                    for acc, x in zip(out[k], policy_inputs(cfg, imgs[i], gaze[i], proprio(s))):
                        acc.append(x)
            bar.update(len(part))
    return {k: tuple(torch.as_tensor(np.stack(a)) for a in v) for k, v in out.items()}


def train_policy(net, inputs, motion, grasp, epochs, seed, lr=1e-3, batch=32, label="", log=print):
    """Adam on the head's loss of the motion (policy.head_loss) + the grasp's cross-entropy; eval
    mode after."""
    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)
    init_head(net, motion, seed)
    opt = torch.optim.Adam(net.parameters(), lr=lr)
    sched = torch.optim.lr_scheduler.CosineAnnealingLR(opt, max(1, epochs))
    motion, grasp = torch.as_tensor(motion), torch.as_tensor(grasp)
    views, centres, prop = inputs
    t0 = time.monotonic()
    for ep in range(epochs):
        order = torch.as_tensor(rng.permutation(len(motion)))
        tot, n = 0.0, 0
        net.train()
        for b0 in range(0, len(order), batch):
            idx = order[b0:b0 + batch]
            pm, pg = net(views[idx], centres[idx], prop[idx])
            loss = (head_loss(net.cfg, pm, motion[idx])
                    + F.binary_cross_entropy_with_logits(pg, grasp[idx]))
            opt.zero_grad()
            loss.backward()
            opt.step()
            tot += float(loss.detach()) * len(idx)
            n += len(idx)
        sched.step()
        log("[%6.1f s] %-24s epoch %d/%d  loss %.4f  (%d samples)" % (
            time.monotonic() - t0, label, ep + 1, epochs, tot / n, n))
    net.eval()
    return net


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--bags", required=True)
    ap.add_argument("--mdn", default=os.path.join(REPO, "models", "imitation", "gaze_mdn.npz"))
    ap.add_argument("--models", default=os.path.join(REPO, "models", "imitation"))
    ap.add_argument("--seeds", default="0,1,2,3")
    ap.add_argument("--epochs", type=int, default=20)
    ap.add_argument("--train", default="op1,op2")
    ap.add_argument("--scenes", default="lined_up",
                    help="scenes of the sessions to learn from (the closed loop's training scene)")
    ap.add_argument("--action", default="keypose", choices=sorted(REPLAN_S))
    ap.add_argument("--head", default="grid", choices=HEADS,
                    help="how the keypose is read out (imitation.policy; mdn and grid: keypose)")
    ap.add_argument("--components", type=int, default=5, help="the mdn head's components")
    ap.add_argument("--kinds", default="gaze_policy,image_policy")
    ap.add_argument("--threads", type=int, default=1)
    a = ap.parse_args(argv)
    torch.set_num_threads(a.threads)
    try:
        kinds = parse_choices(a.kinds, KINDS, "kind")
        mdn, _ = modelfile.load(a.mdn, kind="mdn")
        ops = set(a.train.split(","))
        sessions = [x for d in a.bags.split(",") for x in read_sessions(d, ops)
                    if x.scene in a.scenes.split(",")]
    except (OSError, ValueError) as exc:
        print("train_policy: %s" % exc, file=sys.stderr)
        return 2
    samples = bc_samples(sessions)
    if not samples:
        print("train_policy: no successful trials with images of %s in %s under %s"
              % (a.train, a.scenes, a.bags), file=sys.stderr)
        return 2
    motion, grasp, keep = targets(a.action, samples)
    samples = [s for s, k in zip(samples, keep) if k]
    motion, grasp = motion[keep], grasp[keep]
    trials = len({(s.bag, k) for s in sessions for k, e in s.trials.items() if e.success})
    print("train_policy: %d samples of %d successful trials (%s), action %s"
          % (len(samples), trials, a.train, a.action), flush=True)
    cam = sessions[0].camera
    head = a.head if a.action == "keypose" else "regress"
    cfgs = {k: config_for(a.action, k, cam.width, cam.height, head, a.components) for k in kinds}
    inputs = precompute(mdn, cfgs, samples)
    os.makedirs(a.models, exist_ok=True)
    for seed in (int(s) for s in a.seeds.split(",")):
        for kind in kinds:
            cls = KINDS[kind][0]
            net = train_policy(seeded(cls, cfgs[kind], seed), inputs[kind], motion, grasp,
                               a.epochs, seed, label="%s %s s%d" % (kind, a.action, seed),
                               log=lambda s: print(s, flush=True))
            modelfile.save(os.path.join(a.models, "%s_s%d.npz" % (kind, seed)), net,
                           {"train_operators": a.train.split(","), "samples": len(samples),
                            "trials": trials, "epochs": a.epochs, "seed": seed,
                            "mdn": os.path.basename(a.mdn), "bags": a.bags.split(",")})
    return 0


if __name__ == "__main__":
    sys.exit(main())
