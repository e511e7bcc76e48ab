"""The per-object cache of AoiAnalyzer gives the uncached path's results bit for bit."""
import numpy as np
import pytest

from gaze_intent_nodes.aoi.analysis import AoiAnalyzer
from gaze_intent_nodes.aoi.examples import direction_to, lined_up_scene
from gaze_intent_nodes.aoi.scene import KIND_EFFECTOR, SHAPE_MESH, ObjectDesc, SceneDesc


def _same(a, b):
    assert a.names == b.names and a.object_names == b.object_names
    assert np.array_equal(a.likelihoods, b.likelihoods) and np.array_equal(a.visible_fraction, b.visible_fraction)


@pytest.mark.parametrize("kw", [dict(), dict(n=10, m=9, spacing=0.1), dict(place_visible=(False, True))])
def test_cached_equals_uncached_with_moving_gripper(kw):
    sc = lined_up_scene(**kw)
    rng = np.random.default_rng(3)
    new, ref = AoiAnalyzer(), AoiAnalyzer(cache=False)
    targets = [o.position for o in sc.objects if o.kind != 3]
    for i in range(300):
        g = direction_to(sc, np.asarray(targets[i % len(targets)]) + rng.normal(0, 0.05, 3))
        if i % 4 == 0:
            s = sc                                            # back to the original pose
        elif i % 4 == 1:                                      # near / behind the eye
            s = sc.with_effector_pose(sc.viewer_position + rng.normal(0, 0.2, 3), rng.normal(size=4))
        else:
            s = sc.with_effector_pose((rng.normal(0, 0.4), rng.normal(0, 0.4), rng.uniform(0, 0.6)),
                                      rng.normal(size=4))
        _same(new.analyze(g, s), ref.analyze(g, s))


def test_cache_follows_geometry_and_visibility_changes():
    rng = np.random.default_rng(5)
    new, ref = AoiAnalyzer(), AoiAnalyzer(cache=False)
    base = lined_up_scene()
    h = 0.03
    for i in range(60):
        # a gripper mesh whose shape changes (finger opening) and a place target that appears
        w = 0.02 + 0.01 * (i % 5)
        v = np.array([[sx * w, sy * h, sz * h] for sz in (-1, 1) for sy in (-1, 1) for sx in (-1, 1)])
        quads = [(0, 2, 3, 1), (4, 5, 7, 6), (0, 1, 5, 4), (2, 6, 7, 3), (0, 4, 6, 2), (1, 3, 7, 5)]
        t = np.array([tr for a, b, c, d in quads for tr in ((a, b, c), (a, c, d))])
        objs = [o for o in base.objects if o.kind != KIND_EFFECTOR]
        if i % 7 == 3:
            objs = [ObjectDesc(o.name, o.kind, o.index, o.shape, o.dimensions, o.position, o.quat,
                               not o.visible if o.name == "place_1" else o.visible) for o in objs]
        objs.append(ObjectDesc("gripper", KIND_EFFECTOR, 0, SHAPE_MESH, (0, 0, 0),
                               (0.0, 0.1 * (i % 3), 0.3), (0, 0, 0, 1), True, v, t))
        sc = SceneDesc(base.viewer_position, base.viewer_quat, objs)
        g = direction_to(sc, np.array([0.0, 0.1 * (i % 3), 0.3]) + rng.normal(0, 0.05, 3))
        _same(new.analyze(g, sc), ref.analyze(g, sc))
