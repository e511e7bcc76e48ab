"""Behaviour cloning of the gaze-cropped policy and of the whole-image baseline on the
successful trials of the training operators.

    python -m gaze_intent_experiments.imitation.train_policy --bags DIR [--mdn models/imitation/gaze_mdn.npz]
        [--models models/imitation] [--seeds 0,1,2,3] [--epochs 8] [--train op1,op2]

Samples: every image of the pick and place phases of a successful trial. Target: the
commanded TCP velocity over the next data.POLICY_HORIZON_S and the commanded grasp then.
The MDN's gaze points are computed once, without gradients, before training (the policy's
loss never reaches the MDN). One model file per policy kind and training seed.
"""
import argparse
import os
import sys
import time

import numpy as np
import torch
from torch.nn import functional as F

from gaze_intent_core.imitation import modelfile
from gaze_intent_core.imitation.policy import (VEL_SCALE, GazePolicy, ImagePolicy, PolicyConfig, gaze_points,
                                               policy_inputs)

from .data import POLICY_HORIZON_S, decode_batch, read_sessions
from .train_mdn import REPO, seeded


def bc_samples(sessions):
    out = []
    for s in sessions:
        ok = {k for k, ev in s.trials.items() if ev.success}
        out += [x for x in s.samples if x.trial_id in ok and x.phase in ("pick", "place")]
    return out


def proprio(x):
    return np.concatenate([x.tcp, [1.0 if x.grasp else 0.0]])


def with_gaze(mdn, samples, batch=64):
    """The MDN's two predicted gaze points (N, K, 2) px of every sample."""
    out = [gaze_points(mdn, decode_batch(samples[b:b + batch])) for b in range(0, len(samples), batch)]
    return np.concatenate(out)


def batch_tensors(cfg, samples, gaze):
    imgs = decode_batch(samples)
    parts = [policy_inputs(cfg, imgs[i], gaze[i], proprio(s)) for i, s in enumerate(samples)]
    return tuple(torch.as_tensor(np.stack(p)) for p in zip(*parts))


def train_policy(net, samples, gaze, epochs, seed, lr=1e-3, batch=32, label="", log=print):
    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)
    opt = torch.optim.Adam(net.parameters(), lr=lr)
    vel = torch.as_tensor(np.stack([(s.next_command - s.command) / POLICY_HORIZON_S / VEL_SCALE for s in samples]),
                          dtype=torch.float32)
    grasp = torch.as_tensor([1.0 if s.next_grasp else 0.0 for s in samples])
    t0 = time.monotonic()
    for ep in range(epochs):
        order = rng.permutation(len(samples))
        tot, n = 0.0, 0
        net.train()
        for b0 in range(0, len(order), batch):
            idx = order[b0:b0 + batch]
            v, c, p = batch_tensors(net.cfg, [samples[i] for i in idx], gaze[idx])
            pv, pg = net(v, c, p)
            loss = F.mse_loss(pv, vel[idx]) + F.binary_cross_entropy_with_logits(pg, grasp[idx])
            opt.zero_grad()
            loss.backward()
            opt.step()
            tot += float(loss.detach()) * len(idx)
            n += len(idx)
        log("[%6.1f s] %-16s epoch %d/%d  loss %.4f  (%d samples)" % (time.monotonic() - t0, label, ep + 1,
                                                                     epochs, tot / n, n))
    net.eval()
    return net


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--bags", required=True)
    ap.add_argument("--mdn", default=os.path.join(REPO, "models", "imitation", "gaze_mdn.npz"))
    ap.add_argument("--models", default=os.path.join(REPO, "models", "imitation"))
    ap.add_argument("--seeds", default="0,1,2,3")
    ap.add_argument("--epochs", type=int, default=8)
    ap.add_argument("--train", default="op1,op2")
    ap.add_argument("--threads", type=int, default=1)
    a = ap.parse_args(argv)
    torch.set_num_threads(a.threads)
    try:
        mdn, _ = modelfile.load(a.mdn, kind="mdn")
        sessions = read_sessions(a.bags, set(a.train.split(",")))
    except (OSError, ValueError) as exc:
        print("train_policy: %s" % exc, file=sys.stderr)
        return 2
    samples = bc_samples(sessions)
    if not samples:
        print("train_policy: no successful trials with images of %s under %s" % (a.train, a.bags), file=sys.stderr)
        return 2
    cam = sessions[0].camera
    gaze = with_gaze(mdn, samples)
    print("train_policy: %d samples of %d successful trials (%s)" % (
        len(samples), len({(s.bag, k) for s in sessions for k, e in s.trials.items() if e.success}), a.train),
        flush=True)
    os.makedirs(a.models, exist_ok=True)
    crop = max(8, round(40 / 256 * cam.width))
    for seed in (int(s) for s in a.seeds.split(",")):
        for cls, views in ((GazePolicy, 2), (ImagePolicy, 1)):
            cfg = PolicyConfig(width=cam.width, height=cam.height, crop=crop, views=views)
            net = train_policy(seeded(cls, cfg, seed), samples, gaze, a.epochs, seed, label="%s s%d" % (cls.kind, seed),
                               log=lambda s: print(s, flush=True))
            modelfile.save(os.path.join(a.models, "%s_s%d.npz" % (cls.kind, seed)), net,
                           {"train_operators": a.train.split(","), "samples": len(samples), "epochs": a.epochs,
                            "seed": seed, "mdn": os.path.basename(a.mdn)})
    return 0


if __name__ == "__main__":
    sys.exit(main())
