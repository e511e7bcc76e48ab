"""Train the gaze MDN and the regression baseline on the training operators' images, and
score them with the centre-bias and uniform baselines on the held-out operators (the
seed's Table I).

    python -m gaze_intent_experiments.imitation.train_mdn --bags DIR [--models models/imitation]
        [--report reports/imitation] [--epochs 6] [--seed 0] [--train op1,op2] [--test op3,op4]

Images are decoded per batch (data.decode_batch). Maps are scored on a grid of half the
image size; the fixation density blurs the gaze points by 1 degree of visual angle.
"""
import argparse
import json
import os
import sys
import time

import numpy as np
import torch

from gaze_intent_core.imitation import metrics as sm
from gaze_intent_core.imitation import modelfile
from gaze_intent_core.imitation.mdn import (GazeMDN, GazeRegressor, NetConfig, mixture_density_map,
                                            mixture_log_prob, to_normalised, to_pixels)

from .data import decode_batch, read_sessions

HERE = os.path.dirname(os.path.realpath(__file__))
REPO = os.path.normpath(os.path.join(HERE, "..", "..", "..", ".."))
GRID_DIV = 2
MAX_TEST_IMAGES = 1200


def gaze_samples(sessions):
    """Samples with a gaze point inside their image."""
    out = []
    for s in sessions:
        w, h = s.camera.width, s.camera.height
        out += [x for x in s.samples if np.isfinite(x.gaze).all() and 0 <= x.gaze[0] < w
                and 0 <= x.gaze[1] < h and len(x.points)]
    return out


def seeded(cls, cfg, seed):
    """A network whose initial weights depend on the seed only."""
    torch.manual_seed(seed)
    return cls(cfg)


def train_net(net, samples, width, height, epochs, seed, lr=1e-3, batch=32, label="mdn",
              log=print):
    """Adam on the negative log-likelihood (MDN) or the squared error (regression), in normalised
    coordinates."""
    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)
    opt = torch.optim.Adam(net.parameters(), lr=lr)
    targets = torch.as_tensor(to_normalised(np.stack([s.gaze for s in samples]), width, height),
                              dtype=torch.float32)
    t0 = time.monotonic()
    for ep in range(epochs):
        order = rng.permutation(len(samples))
        total, n = 0.0, 0
        net.train()
        for b0 in range(0, len(order), batch):
            idx = order[b0:b0 + batch]
            img = torch.as_tensor(decode_batch([samples[i] for i in idx]))
            y = targets[idx]
            out = net(img)
            loss = (-mixture_log_prob(y, *out).mean() if net.kind == "mdn"
                    else ((out - y) ** 2).sum(dim=1).mean())
            opt.zero_grad()
            loss.backward()
            opt.step()
            total += float(loss.detach()) * len(idx)
            n += len(idx)
        log("[%6.1f s] %-10s epoch %d/%d  loss %.4f  (%d images)" % (
            time.monotonic() - t0, label, ep + 1, epochs, total / n, n))
    net.eval()
    return net


@torch.no_grad()
def predict(net, samples, batch=64):
    outs = []
    for b0 in range(0, len(samples), batch):
        o = net(torch.as_tensor(decode_batch(samples[b0:b0 + batch])))
        o = o if isinstance(o, tuple) else (o,)
        outs.append(tuple(a.numpy().astype(float) for a in o))
    return [np.concatenate(parts) for parts in zip(*outs)]


def gaussian_map(centre_px, sd_px, width, height):
    gh, gw = height // GRID_DIV, width // GRID_DIV
    u = (np.arange(gw) + 0.5) * GRID_DIV
    v = (np.arange(gh) + 0.5) * GRID_DIV
    return np.exp(-0.5 * ((u[None, :] - centre_px[0]) / sd_px[0]) ** 2
                  - 0.5 * ((v[:, None] - centre_px[1]) / sd_px[1]) ** 2)


def score(maps, samples, sigma_grid):
    """Mean (and standard error) of each metric over the images."""
    per = {k: [] for k in sm.METRICS}
    for m, s in zip(maps, samples):
        r = sm.all_metrics(m, s.points / GRID_DIV, sigma_grid)
        for k in sm.METRICS:
            per[k].append(r[k])
    return {k: {"mean": float(np.nanmean(v)),
                "sem": float(np.nanstd(v) / np.sqrt(max(1, np.isfinite(v).sum())))}
            for k, v in per.items()}


def evaluate(mdn, reg, reg_sd, train, test, width, height, f_px):
    """Table I rows: every method's metrics on the test images."""
    gh, gw = height // GRID_DIV, width // GRID_DIV
    sigma_grid = f_px * np.tan(np.radians(1.0)) / GRID_DIV
    tg = np.stack([s.gaze for s in train])
    centre_sd = tg.std(axis=0)
    rows = {}
    rows["uniform"] = score([np.ones((gh, gw))] * len(test), test, sigma_grid)
    centre = gaussian_map(np.array([width / 2, height / 2]), centre_sd, width, height)
    rows["centre bias"] = score([centre] * len(test), test, sigma_grid)
    (pt,) = predict(reg, test)
    pts = to_pixels(pt, width, height)
    rows["regression MLP"] = score([gaussian_map(p, reg_sd, width, height) for p in pts], test,
                                   sigma_grid)
    mu, ls, rho, lw = predict(mdn, test)
    maps = [mixture_density_map(mu[i], ls[i], rho[i], lw[i], width, height, grid=(gh, gw))
            for i in range(len(test))]
    rows["MDN (ours)"] = score(maps, test, sigma_grid)
    return rows


def table_md(rows, n_test, ops):
    heads = ("%s %s" % (k, "↑" if sm.HIGHER_IS_BETTER[k] else "↓") for k in sm.METRICS)
    lines = ["| method | " + " | ".join(heads) + " |", "|---" * (len(sm.METRICS) + 1) + "|"]
    for name, r in rows.items():
        cells = ("%.3f ± %.3f" % (r[k]["mean"], r[k]["sem"]) for k in sm.METRICS)
        lines.append("| %s | " % name + " | ".join(cells) + " |")
    lines.append("")
    lines.append("%d test images of %s (mean ± standard error over images)."
                 % (n_test, ", ".join(ops)))
    return "\n".join(lines)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--bags", required=True)
    ap.add_argument("--models", default=os.path.join(REPO, "models", "imitation"))
    ap.add_argument("--report", default=os.path.join(REPO, "reports", "imitation"))
    ap.add_argument("--epochs", type=int, default=6)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--train", default="op1,op2")
    ap.add_argument("--test", default="op3,op4")
    ap.add_argument("--threads", type=int, default=1)
    a = ap.parse_args(argv)
    torch.set_num_threads(a.threads)
    train_ops, test_ops = a.train.split(","), a.test.split(",")
    try:
        train_s = read_sessions(a.bags, set(train_ops))
        test_s = read_sessions(a.bags, set(test_ops))
    except (OSError, ValueError) as exc:
        print("train_mdn: %s" % exc, file=sys.stderr)
        return 2
    train, test = gaze_samples(train_s), gaze_samples(test_s)
    if not train or not test:
        print("train_mdn: no images with gaze for %s / %s under %s" % (a.train, a.test, a.bags),
              file=sys.stderr)
        return 2
    cam = train_s[0].camera
    w, h = cam.width, cam.height
    print("train_mdn: %d training images (%s), %d test images (%s), %dx%d"
          % (len(train), a.train, len(test), a.test, w, h), flush=True)
    cfg = NetConfig(width=w, height=h)
    mdn = train_net(seeded(GazeMDN, cfg, a.seed), train, w, h, a.epochs, a.seed, label="mdn",
                    log=lambda s: print(s, flush=True))
    reg = train_net(seeded(GazeRegressor, cfg, a.seed), train, w, h, a.epochs, a.seed,
                    label="regression", log=lambda s: print(s, flush=True))
    (ptr,) = predict(reg, train)
    residual = to_pixels(ptr, w, h) - np.stack([s.gaze for s in train])
    reg_sd = np.sqrt((residual ** 2).mean(axis=0))
    os.makedirs(a.models, exist_ok=True)
    meta = {"train_operators": train_ops, "images": len(train), "epochs": a.epochs, "seed": a.seed,
            "bags": os.path.abspath(a.bags)}
    modelfile.save(os.path.join(a.models, "gaze_mdn.npz"), mdn, meta)
    modelfile.save(os.path.join(a.models, "gaze_regression.npz"), reg,
                   dict(meta, residual_sd_px=reg_sd.tolist()))
    rng = np.random.default_rng(a.seed)
    pick = rng.choice(len(test), min(len(test), MAX_TEST_IMAGES), replace=False)
    eval_test = [test[i] for i in sorted(pick)]
    rows = evaluate(mdn, reg, reg_sd, train, eval_test, w, h, cam.f)
    os.makedirs(a.report, exist_ok=True)
    with open(os.path.join(a.report, "mdn_metrics.json"), "w") as f:
        json.dump({"rows": rows, "test_images": len(eval_test), "train_images": len(train),
                   "meta": meta}, f, indent=1)
    md = table_md(rows, len(eval_test), test_ops)
    with open(os.path.join(a.report, "mdn_table.md"), "w") as f:
        f.write("# Gaze prediction on held-out operators (seed 000, Table I)\n\n" + md + "\n")
    print(md)
    return 0


if __name__ == "__main__":
    sys.exit(main())
