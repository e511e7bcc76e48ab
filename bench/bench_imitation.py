"""Benchmark of seed 000's parts (not a test), each beside a reference in the same run:

1. Inference per image on one core (torch.set_num_threads(1)): JPEG decode, the gaze MDN,
   crops + the gaze-cropped policy, the whole-image baseline policy; the reference is the
   PyBullet render of the same image (TinyRenderer, 160 x 120).
2. The generator with and without the operator's view: one session of one trial, CPU
   seconds and bag bytes, view off vs --view-rate 10 (same seed, same process, one after the other).

Writes bench/results/imitation.json and prints a markdown table.
Run: source tools/env.sh && python bench/bench_imitation.py [--models models/imitation]
"""
import argparse
import json
import os
import sys
import tempfile
import time

import numpy as np

TOP = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path[:0] = [os.path.join(TOP, "src", "teleop_sim_node"), os.path.join(TOP, "src", "gaze_intent_nodes")]


def _median_ms(fn, n):
    ts = []
    for _ in range(n):
        t0 = time.process_time()
        fn()
        ts.append(time.process_time() - t0)
    return 1e3 * float(np.median(ts))


def inference(models, n=50):
    import torch

    from gaze_intent_core.imitation import modelfile
    from gaze_intent_core.imitation.mdn import GazeMDN, NetConfig
    from gaze_intent_core.imitation.policy import GazePolicy, ImagePolicy, PolicyConfig
    from gaze_intent_core.imitation.runtime import PolicyDriver
    from teleop_sim_node.world.scene import load_scene
    from teleop_sim_node.world.sim import GripperWorld
    from teleop_sim_node.world.view import OperatorView, decode_jpeg

    torch.set_num_threads(1)

    def load(name, fallback):
        path = os.path.join(models, name)
        return modelfile.load(path)[0] if os.path.exists(path) else fallback.eval()

    mdn = load("gaze_mdn.npz", GazeMDN(NetConfig()))
    gp = load("gaze_policy_s0.npz", GazePolicy(PolicyConfig()))
    ip = load("image_policy_s0.npz", ImagePolicy(PolicyConfig(views=1)))
    world = GripperWorld(load_scene("lined_up"), 0.01, 3, seed=1)
    view = OperatorView(world, 160, 120)
    rgb, jpeg = view.frame()
    tcp = np.array([-0.4, 0.0, 0.3])

    def policy(net):
        driver = PolicyDriver(mdn, net)        # what the closed loop and the node run per image
        return lambda: driver.act(rgb, tcp, False)

    with torch.no_grad():
        out = {"render_ms (reference)": _median_ms(lambda: world.render(160, 120), n),
               "jpeg_decode_ms": _median_ms(lambda: decode_jpeg(jpeg), n),
               "mdn_ms": _median_ms(lambda: mdn(torch.as_tensor(rgb[None])), n),
               "mdn+gaze_policy_ms": _median_ms(policy(gp), n),
               "mdn+image_policy_ms": _median_ms(policy(ip), n)}
    world.close()
    return out


def generation():
    from teleop_sim_node.world.protocol import Schedule, TrialSpec
    from gaze_intent_nodes.bag.writer import BagWriter
    from gaze_intent_experiments.datagen.generate import profile_path
    from gaze_intent_experiments.datagen.loop import SessionLoop, SessionSpec

    out = {}
    with tempfile.TemporaryDirectory() as d:
        for rate in (0.0, 10.0):
            path = os.path.join(d, "bag_%g_%d" % (rate, len(out)))
            t0 = time.process_time()
            with BagWriter(path) as w:
                spec = SessionSpec("lined_up", profile_path("op1"),
                                   Schedule([TrialSpec("lined_up", 1, 2, seed=5)]).trials, 11, 1.0,
                                   view_rate=rate)
                loop = SessionLoop(spec, writer=w)
                loop.run()
            cpu = time.process_time() - t0
            size = sum(os.path.getsize(os.path.join(path, f)) for f in os.listdir(path))
            out["view %g Hz" % rate] = {"cpu_s": round(cpu, 2), "bytes": size, "sim_s": round(loop.world.time, 2)}
    off, on = out["view 0 Hz"], out["view 10 Hz"]
    out["ratio"] = {"cpu": round(on["cpu_s"] / off["cpu_s"], 3), "bytes": round(on["bytes"] / off["bytes"], 3)}
    return out


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--models", default=os.path.join(TOP, "models", "imitation"))
    ap.add_argument("--out", default=os.path.join(TOP, "bench", "results", "imitation.json"))
    ap.add_argument("--no-generation", action="store_true", help="inference only")
    a = ap.parse_args(argv)
    res = {"inference": inference(a.models), "load_avg": os.getloadavg()}
    if not a.no_generation:
        res["generation"] = generation()
    os.makedirs(os.path.dirname(a.out), exist_ok=True)
    with open(a.out, "w") as f:
        json.dump(res, f, indent=1)
    print("| inference, one core | ms per image (median CPU) |\n|---|---|")
    for k, v in res["inference"].items():
        print("| %s | %.2f |" % (k, v))
    g = res.get("generation")
    if g is None:
        return 0
    print("\n| generator, one trial | CPU s | bag bytes |\n|---|---|---|")
    for k in ("view 0 Hz", "view 10 Hz"):
        print("| %s | %.2f | %d |" % (k, g[k]["cpu_s"], g[k]["bytes"]))
    print("| ratio | %.3f | %.3f |" % (g["ratio"]["cpu"], g["ratio"]["bytes"]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
