"""AoiAnalyzer, which keeps each object's view until it moves, gives the results of the slow
reference that recomputes everything (aoi_reference.py) bit for bit."""
import numpy as np
import pytest

from aoi_reference import ReferenceAoiAnalyzer
from gaze_intent_core.aoi.analysis import AoiAnalyzer
from gaze_intent_core.aoi.examples import direction_to, lined_up_scene
from gaze_intent_core.aoi.scene import KIND_EFFECTOR, SHAPE_MESH, ObjectDesc, SceneDesc


def _same(a, b):
    assert a.names == b.names and a.object_names == b.object_names
    assert np.array_equal(a.likelihoods, b.likelihoods) and np.array_equal(a.visible_fraction, b.visible_fraction)


@pytest.mark.parametrize("kw", [dict(), dict(n=10, m=9, spacing=0.1), dict(place_visible=(False, True))])
def test_cached_equals_uncached_with_moving_gripper(kw):
    sc = lined_up_scene(**kw)
    rng = np.random.default_rng(3)
    new, ref = AoiAnalyzer(), ReferenceAoiAnalyzer()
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
    new, ref = AoiAnalyzer(), ReferenceAoiAnalyzer()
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


# ---- meshes that are a union of closed convex bodies (the gripper's four boxes) ---------------
from gaze_intent_core.aoi import object_geometry                            # noqa: E402
from gaze_intent_core.aoi.mesh import box_mesh, convex_parts, mesh_topology  # noqa: E402

# a gripper-like union of boxes (centre, size), palm/wrist and palm/fingers touching or overlapping
_BOXES = [((0.0, 0.0, 0.11), (0.05, 0.18, 0.03)), ((0.0, 0.0, 0.1425), (0.04, 0.04, 0.035)),
          ((0.0, 0.04, 0.045), (0.025, 0.015, 0.10)), ((0.0, -0.04, 0.045), (0.025, 0.015, 0.10))]


def _boxes_mesh(boxes):
    vs, ts = [], []
    for k, (c, size) in enumerate(boxes):
        m = box_mesh(size)
        vs.append(m.vertices + np.asarray(c))
        ts.append(m.triangles + 8 * k)
    return np.vstack(vs), np.vstack(ts)


def _gripper_scene(v, t, position=(0.0, 0.0, 0.3), quat=(0, 0, 0, 1)):
    base = lined_up_scene()
    objs = [o for o in base.objects if o.kind != KIND_EFFECTOR]
    objs.insert(3, ObjectDesc("gripper", KIND_EFFECTOR, 0, SHAPE_MESH, (0, 0, 0), tuple(position), tuple(quat),
                              True, v, t))
    return SceneDesc(base.viewer_position, base.viewer_quat, objs)


def test_convex_parts_detects_a_union_of_boxes_and_nothing_else():
    v, t = _boxes_mesh(_BOXES)
    p = convex_parts(v, t)
    assert p is not None and p.n_parts == 4 and p.n_planes == 6            # coplanar triangle pairs merged
    assert [len(x) for x in p.part_vertices] == [8] * 4
    for q in range(4):                                                       # each box's own planes
        n, o = p.normals[6 * q:6 * q + 6], p.offsets[6 * q:6 * q + 6]
        vq = v[p.part_vertices[q]]
        assert np.allclose(np.abs(n).sum(1), 1) and (vq @ n.T <= o + 1e-12).all()
        assert (np.isclose(vq @ n.T, o).sum(0) == 4).all()                  # 4 corners on each face
    box = box_mesh((0.1, 0.2, 0.3))
    assert convex_parts(box.vertices, box.triangles).n_parts == 1          # one box: one part
    # a non-convex component: one corner of a box pushed inwards (a dent), the others still boxes
    vd = v.copy()
    c = np.asarray(_BOXES[0][0])
    vd[7] = c + 0.3 * (v[7] - c)
    assert convex_parts(vd, t) is None
    assert mesh_topology(t[:-1], len(v)) is None                             # open: a triangle missing
    assert convex_parts(v, t[:-1]) is None
    assert convex_parts(v, t[:, ::-1]) is None                               # inward (CW) triangles
    flat = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], float)                # a closed but flat sheet
    assert convex_parts(flat, np.array([[0, 1, 2], [0, 2, 1]])) is None
    doubled = np.vstack([t, t])                                              # every edge twice
    assert mesh_topology(doubled, len(v)) is None


def _l_shape():
    """A closed, outward, non-convex L-shaped prism (one component): 8 + 8 vertices, 28 triangles."""
    prof = np.array([[0, 0], [2, 0], [2, 1], [1, 1], [1, 2], [0, 2]], float) * 0.05   # CCW seen from +z
    n = len(prof)
    v = np.vstack([np.column_stack([prof, np.zeros(n)]), np.column_stack([prof, np.full(n, 0.05)])])
    tris = []
    for i in range(n):
        j = (i + 1) % n
        tris += [(i, j, j + n), (i, j + n, i + n)]
    bottom = [(0, 5, 3), (0, 3, 1), (1, 3, 2), (5, 4, 3)]                    # fan of the L, CW from +z
    tris += bottom + [(c + n, b + n, a + n) for a, b, c in bottom]
    return v, np.array(tris)


def test_convex_parts_rejects_a_closed_nonconvex_component():
    v, t = _l_shape()
    assert mesh_topology(t, len(v)) is not None                              # closed and oriented
    assert convex_parts(v, t) is None
    vb, tb = _boxes_mesh(_BOXES[:2])
    assert convex_parts(np.vstack([vb, v]), np.vstack([tb, t + len(vb)])) is None   # boxes + an L
    assert convex_parts(vb, tb) is not None
    # and such a mesh keeps the per-triangle path (its results still the cached == uncached ones)
    sc = _gripper_scene(v, t)
    new, ref = AoiAnalyzer(), ReferenceAoiAnalyzer()
    g = direction_to(sc, np.array([0.05, 0.05, 0.3]))
    _same(new.analyze(g, sc), ref.analyze(g, sc))
    assert new._layout.views[3].geom.parts is None and ref._raster_mesh == [3] and not ref._raster_parts


def _gripper_pixels(scene, gaze, parts):
    """(AoiResult, {(row, col): depth} of the gripper's hit pixels) with the union-of-parts path
    or (parts=False) the per-triangle Moeller-Trumbore path."""
    orig = object_geometry.convex_parts
    if not parts:
        object_geometry.convex_parts = lambda *a, **k: None
    try:
        an = AoiAnalyzer()
        res = an.analyze(gaze, scene)
    finally:
        object_geometry.convex_parts = orig
    assert (an._layout.views[3].geom.parts is not None) == parts
    st = an._layout.views[3]
    return res, {(int(r), int(c)): d for r, c, d, h in zip(st.raster.rows, st.raster.cols, st.depth, st.hit) if h}


def test_union_of_parts_equals_the_per_triangle_test():
    v, t = _boxes_mesh(_BOXES)
    sc = _gripper_scene(v, t)
    rng = np.random.default_rng(11)
    n_px = n_diff = 0
    for i in range(150):
        pos = (rng.normal(0, 0.3), rng.normal(0, 0.3), rng.uniform(0.05, 0.6))
        if i % 10 == 9:                                  # straddling the eye plane, or the eye inside a box
            pos = np.asarray(sc.viewer_position) + rng.normal(0, 0.08, 3)
        s = sc.with_effector_pose(pos, rng.normal(size=4))
        g = direction_to(s, np.asarray(pos) + rng.normal(0, 0.05, 3))
        (ra, pa), (rb, pb) = _gripper_pixels(s, g, True), _gripper_pixels(s, g, False)
        diff = set(pa) ^ set(pb)
        n_px += len(pb)
        n_diff += len(diff)
        assert len(diff) <= 3                            # at most a few silhouette-edge pixels
        common = sorted(set(pa) & set(pb))
        da, db = np.array([pa[k] for k in common]), np.array([pb[k] for k in common])
        np.testing.assert_allclose(da, db, rtol=1e-9, atol=1e-12)
        if not diff:
            np.testing.assert_allclose(ra.likelihoods, rb.likelihoods, rtol=0, atol=1e-9)
            np.testing.assert_allclose(ra.visible_fraction, rb.visible_fraction, rtol=0, atol=1e-9)
    assert n_px > 3000 and n_diff <= 1e-3 * n_px
    # the eye inside one of the boxes (which then hides nothing, as no triangle of it faces the eye)
    from gaze_intent_core.geometry import quat_to_matrix
    seen = 0
    for i in range(40):
        c, size = _BOXES[i % 2]
        inside = np.asarray(c) + rng.uniform(-0.4, 0.4, 3) * np.asarray(size)
        q = rng.normal(size=4)
        pos = np.asarray(sc.viewer_position) - quat_to_matrix(q / np.linalg.norm(q)) @ inside
        s = sc.with_effector_pose(pos, q)
        g = direction_to(s, np.asarray(pos))
        (ra, pa), (rb, pb) = _gripper_pixels(s, g, True), _gripper_pixels(s, g, False)
        # (the parts' hulls may find more: a box around the eye is clipped at the near plane into
        # huge polygons whose straight-edged raster misses pixels its exact ray test would take)
        assert len(set(pb) - set(pa)) <= 3
        common = sorted(set(pa) & set(pb))
        np.testing.assert_allclose([pa[k] for k in common], [pb[k] for k in common], rtol=1e-9, atol=1e-12)
        seen += len(common) > 0
    assert seen >= 5


def test_cached_equals_uncached_for_a_union_of_parts():
    rng = np.random.default_rng(7)
    new, ref = AoiAnalyzer(), ReferenceAoiAnalyzer()
    t = None
    for i in range(120):
        w = 0.02 + 0.01 * (i // 10 % 4)                  # the fingers move now and then
        boxes = _BOXES[:2] + [((0.0, w, 0.045), (0.025, 0.015, 0.10)), ((0.0, -w, 0.045), (0.025, 0.015, 0.10))]
        v, t_new = _boxes_mesh(boxes)
        t = t_new if t is None else t                    # the same triangle array, as the world sends it
        sc = _gripper_scene(v, t)
        if i % 5 == 0:
            pos = np.asarray(sc.viewer_position) + rng.normal(0, 0.1, 3)   # near / behind / around the eye
        elif i % 5 == 1:
            pos = (0.0, 0.3, 0.28)                       # at a cylinder, partly hiding it
        else:
            pos = (rng.normal(0, 0.3), rng.normal(0, 0.3), rng.uniform(0.05, 0.6))
        s = sc.with_effector_pose(pos, rng.normal(size=4) if i % 3 else (0, 0, 0, 1))
        g = direction_to(s, np.asarray(pos) + rng.normal(0, 0.05, 3))
        _same(new.analyze(g, s), ref.analyze(g, s))
    assert ref._raster_parts == [3] and new._layout.views[3].geom.parts is not None


def _world_gripper(opening):
    from teleop_sim_node.world.sim import gripper_mesh

    v, t = gripper_mesh(opening)
    return np.asarray(v, float), np.asarray(t, np.uint32)


def test_analyzer_equals_reference_on_the_world_gripper_with_nudged_cylinders():
    base = lined_up_scene()
    rng = np.random.default_rng(11)
    new, ref = AoiAnalyzer(), ReferenceAoiAnalyzer()
    cyl = {o.name: o for o in base.objects}
    pos = {n: np.array(o.position) for n, o in cyl.items() if n.startswith("cylinder")}
    reused = 0
    verts, tris = _world_gripper(0.14)
    prev = None
    for i in range(240):
        if i % 6 == 0:                               # the fingers move (a new mesh)
            verts, tris = _world_gripper(0.14 - 0.01 * rng.random())
        for n in pos:                                # the physics nudges resting cylinders
            if rng.random() < 0.6:
                pos[n] = pos[n] + rng.normal(0, 1e-9, 3)
        objs = [ObjectDesc(o.name, o.kind, o.index, o.shape, o.dimensions,
                           tuple(float(c) for c in pos[o.name]) if o.name in pos else o.position, o.quat, o.visible)
                for o in base.objects if o.kind != KIND_EFFECTOR]
        g = (0.05 * np.sin(0.05 * i), 0.3 + 0.1 * np.cos(0.03 * i), 0.25 + 0.1 * np.sin(0.02 * i))
        if i % 40 > 30:
            g = (-0.05, 0.3, 0.28)                   # the gripper rests in front of the cylinders
        objs.append(ObjectDesc("gripper", KIND_EFFECTOR, 0, SHAPE_MESH, (0.0, 0.0, 0.0), g, (0.0, 0.0, 0.0, 1.0), True,
                               verts, tris))
        sc = SceneDesc(base.viewer_position, base.viewer_quat, objs, previous=prev)
        prev = sc
        gaze = direction_to(sc, np.asarray(objs[i % len(objs)].position) + rng.normal(0, 0.03, 3))
        lay = new._layout
        before = {k: lay.views[k].raster.rows for k in lay.raster} if lay is not None else {}
        a, b = new.analyze(gaze, sc), ref.analyze(gaze, sc)
        assert np.array_equal(a.likelihoods, b.likelihoods) and np.array_equal(a.visible_fraction, b.visible_fraction)
        lay = new._layout
        reused += sum(1 for k, r in before.items() if lay.views[k] is not None and lay.views[k].raster.rows is r
                      and sc.objects[k].name.startswith("cylinder"))
    assert reused > 100                              # the raster-reuse path was taken
