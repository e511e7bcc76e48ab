"""The AoI analyzer of this checkout and of the reference (74350d9) in one process, same inputs.

bench_aoi.py's samples (a new gaze and gripper pose each sample, the lined-up scene at
7 and 20 AoIs); both analyzers' outputs are checked equal to the bit first.

    python aoi_same_process.py paired NEW REF [--block 100 --pairs 300]
        short blocks alternating ref/new: the median of the paired CPU ratios (thread time)
    python aoi_same_process.py stages NEW REF [--samples 1000 --rounds 15]
        CPU per sample of each stage on its own, alternating: the moved object's view, its
        occlusion by the table, the depth tests among AoI objects, the integration

NEW is a checkout with src/gaze_intent_core, REF one with src/gaze_intent_nodes (74350d9).
"""
import argparse
import math
import os
import statistics
import sys
import time

import numpy as np


def load(new, ref):
    """(new analysis modules, reference analysis module, their examples modules)."""
    sys.path[:0] = [os.path.join(new, "src", "gaze_intent_core"),
                    os.path.join(ref, "src", "gaze_intent_nodes")]
    from gaze_intent_core.aoi import analysis, examples, integration, object_view, occlusion
    from gaze_intent_nodes.aoi import analysis as old
    from gaze_intent_nodes.aoi import examples as old_examples
    return (analysis, object_view, occlusion, integration), old, (examples, old_examples)


def inputs(ex, scene, n, seed=0):
    """bench_aoi.bench's gaze directions and scenes (the gripper moved) for n samples."""
    rng = np.random.default_rng(seed)
    targets = [o.position for o in scene.objects if o.kind != 3]
    gazes = [ex.direction_to(scene, np.asarray(targets[i % len(targets)]) + rng.normal(0, 0.03, 3))
             for i in range(n)]
    grips = [(0.1 * np.sin(0.01 * i), 0.3 * np.cos(0.013 * i), 0.3 + 0.05 * np.sin(0.02 * i))
             for i in range(n)]
    return gazes, [scene.with_effector_pose(p, (0.0, 0.0, 0.0, 1.0)) for p in grips]


SCENES = (("7", {}), ("20", dict(n=10, m=9, spacing=0.1)))


def setup(mods, old, exs, kw, n):
    (na, *_), (ex_new, ex_old) = mods, exs
    sn, so = ex_new.lined_up_scene(**kw), ex_old.lined_up_scene(**kw)
    gn, scn = inputs(ex_new, sn, n)
    go, sco = inputs(ex_old, so, n)
    an, ao = na.AoiAnalyzer(), old.AoiAnalyzer()
    for g1, s1, g2, s2 in zip(gn, scn, go, sco):
        r1, r2 = an.analyze(g1, s1), ao.analyze(g2, s2)
        assert (r1.likelihoods.tobytes() == r2.likelihoods.tobytes()
                and r1.visible_fraction.tobytes() == r2.visible_fraction.tobytes())
    return an, ao, (sn, gn, scn), (so, go, sco)


def paired(a, mods, old, exs):
    for key, kw in SCENES:
        n = 2000
        an, ao, (_, gn, scn), (_, go, sco) = setup(mods, old, exs, kw, n)

        def block(analyzer, gazes, scenes, lo):
            t0 = time.thread_time()
            for j in range(lo, lo + a.block):
                analyzer.analyze(gazes[j], scenes[j])
            return (time.thread_time() - t0) / a.block * 1e6

        tn, to, ratios = [], [], []
        for i in range(a.pairs):
            lo = (i * a.block) % (n - a.block + 1)
            if i % 2:
                t_new = block(an, gn, scn, lo)
                t_ref = block(ao, go, sco, lo)
            else:
                t_ref = block(ao, go, sco, lo)
                t_new = block(an, gn, scn, lo)
            tn.append(t_new)
            to.append(t_ref)
            ratios.append(t_new / t_ref)
        q = statistics.quantiles(ratios, n=4)
        print("%s AoIs: new %.1f, ref %.1f us per sample (medians of %d blocks of %d); paired "
              "ratio median %.3f (quartiles %.3f-%.3f); load %.1f"
              % (key, statistics.median(tn), statistics.median(to), a.pairs, a.block,
                 statistics.median(ratios), q[0], q[2], os.getloadavg()[0]), flush=True)


def stages(a, mods, old, exs):
    (_, object_view, occlusion, integration) = mods
    for key, kw in SCENES:
        n = a.samples
        an, ao, (sn, gn, scn), (so, go, sco) = setup(mods, old, exs, kw, n)
        lay_n, lay_o = an._layout, ao._layout
        grip = [k for k, o in enumerate(sn.objects) if o.name == "gripper"][0]
        poses = []
        for s in scn:
            rv = s.viewer_rotation
            poses.append(((rv.T @ s.rotations)[grip].copy(),
                          ((s.positions - s.viewer_position) @ rv)[grip].copy()))

        def timed(fn):
            t0 = time.process_time()
            fn()
            return (time.process_time() - t0) / n * 1e6

        def view_new():
            prev = lay_n.views[grip]
            with np.errstate(divide="ignore", invalid="ignore"):
                for r, t in poses:
                    object_view.ObjectView(prev.geom, r, t, an._ctx, True, prev)

        def view_old():
            prev = lay_o.states[grip]
            with np.errstate(divide="ignore", invalid="ignore"):
                for r, t in poses:
                    old._State(0, prev.g, r, t, True, ao._dirs, ao._grid.row_sr, ao._mask, prev)

        def occ_new():
            v = lay_n.views[grip]
            for _ in poses:
                v.static_key = None
                v.occlude_static(lay_n.statics, lay_n.static_key, None)

        def occ_old():
            v = lay_o.states[grip]
            for _ in poses:
                v.static_key = None
                v.occlude_static(lay_o.statics, lay_o.static_key, None)

        drawn_n = [(k, lay_n.views[k]) for k in lay_n.raster if lay_n.views[k].n]
        drawn_o = [(k, lay_o.states[k]) for k in lay_o.raster if lay_o.states[k].n]

        def depth_new():
            for _ in poses:
                occlusion.occlude_each_other(drawn_n, lay_n.writes, {},
                                             [v.visible_sr for _, v in drawn_n],
                                             [v.visible_area for _, v in drawn_n])

        def depth_old():
            for _ in poses:
                lay_o.ztest = {}
                old.AoiAnalyzer._depth_tests(lay_o, drawn_o, [v.srv for _, v in drawn_o],
                                             [v.area for _, v in drawn_o])

        def integ_new():
            weights = [v.visible_sr for _, v in drawn_n]
            for x, y, z in gn:
                az, el = math.atan2(y, x), math.atan2(z, math.hypot(x, y))
                gaz, gel = integration.gaussian_profiles(math.degrees(az), math.degrees(el), 2.0)
                integration.PixelConcat(drawn_n, weights).integrate(gaz, gel, len(sn.objects))

        def integ_old():
            weights = [v.srv for _, v in drawn_o]
            for x, y, z in go:
                az, el = math.atan2(y, x), math.atan2(z, math.hypot(x, y))
                gaz, gel = old.gaussian_profiles(math.degrees(az), math.degrees(el), 2.0)
                cat = old._Cat(drawn_o, weights)
                t = cat.total
                np.bincount(cat.oid[:t], cat.srv[:t] * gel[cat.rows[:t]] * gaz[cat.cols[:t]],
                            len(so.objects)).tolist()

        def full_new():
            for g, s in zip(gn, scn):
                an.analyze(g, s)

        def full_old():
            for g, s in zip(go, sco):
                ao.analyze(g, s)

        cases = [("whole sample", full_new, full_old), ("moved object's view", view_new, view_old),
                 ("its occlusion by the table", occ_new, occ_old),
                 ("depth tests (all pairs)", depth_new, depth_old),
                 ("integration (+ concat build)", integ_new, integ_old)]
        res = {c[0]: ([], []) for c in cases}
        for i in range(a.rounds):
            for name, fn, fo in cases:
                order = ((0, fn), (1, fo)) if i % 2 else ((1, fo), (0, fn))
                for side, f in order:
                    res[name][side].append(timed(f))
        print("%s AoIs (min of %d rounds of %d samples, us per sample; load %.1f)"
              % (key, a.rounds, n, os.getloadavg()[0]))
        for name, (tn, to) in res.items():
            print("  %-30s new %7.1f  ref %7.1f  new - ref %+6.1f" % (name, min(tn), min(to),
                                                                     min(tn) - min(to)))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("mode", choices=("paired", "stages"))
    ap.add_argument("new")
    ap.add_argument("ref")
    ap.add_argument("--block", type=int, default=100)
    ap.add_argument("--pairs", type=int, default=300)
    ap.add_argument("--samples", type=int, default=1000)
    ap.add_argument("--rounds", type=int, default=15)
    a = ap.parse_args(argv)
    mods, old, exs = load(os.path.abspath(a.new), os.path.abspath(a.ref))
    (paired if a.mode == "paired" else stages)(a, mods, old, exs)


if __name__ == "__main__":
    main()
