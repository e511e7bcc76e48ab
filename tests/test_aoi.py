"""AoI analysis core (paper §3.3) against analytic cases and independent quadrature."""
import math

import numpy as np
import pytest

from gaze_intent_core.aoi.analysis import DEFAULT_SIGMA_DEG, HEIGHT, WIDTH, AoiAnalyzer, compute_aoi, heatmap
from gaze_intent_core.aoi.grid import view_grid
from gaze_intent_core.aoi.examples import direction_to, lined_up_scene
from gaze_intent_core.aoi.scene import (KIND_EFFECTOR, KIND_PICKABLE, KIND_PLACE_TARGET, KIND_STATIC,
                                         SHAPE_BOX, SHAPE_CYLINDER, SHAPE_DISK, SHAPE_MESH, AoiInputError,
                                         ObjectDesc, SceneDesc)

I = (0.0, 0.0, 0.0, 1.0)
SIG = math.radians(DEFAULT_SIGMA_DEG)


def az_el_dir(az_deg, el_deg):
    a, e = math.radians(az_deg), math.radians(el_deg)
    return np.array([math.cos(e) * math.cos(a), math.cos(e) * math.sin(a), math.sin(e)])


def square(name, dist, half, flip=False, kind=KIND_PICKABLE, index=0, centre=(0.0, 0.0), visible=True):
    """A square in the plane x = dist facing the viewer at the origin (CCW seen from -x)."""
    cy, cz = centre
    v = np.array([[0, cy - half, cz - half], [0, cy - half, cz + half], [0, cy + half, cz + half],
                  [0, cy + half, cz - half]], float)
    t = np.array([[0, 1, 2], [0, 2, 3]])
    if flip:
        t = t[:, ::-1]
    return ObjectDesc(name, kind, index, SHAPE_MESH, (1.0, 1.0, 1.0), (dist, 0.0, 0.0), I, visible, v, t)


def scene(*objs):
    return SceneDesc((0.0, 0.0, 0.0), I, objs)


def quadrature_mean(dist, half, gaze, n=600):
    """Independent reference: mean of exp(-theta^2/2 sigma^2) over the square's solid angle."""
    s = (np.arange(n) + 0.5) / n * 2 * half - half
    y, z = np.meshgrid(s, s)
    p = np.stack([np.full_like(y, dist), y, z], -1)
    r = np.linalg.norm(p, axis=-1)
    d_omega = dist / r ** 3                      # dA cos / r^2 with cos = dist / r
    theta = np.arccos(np.clip(p @ gaze / r, -1, 1))
    g = np.exp(-theta ** 2 / (2 * SIG ** 2))
    return float((g * d_omega).sum() / d_omega.sum())


def test_gaussian_heatmap_integrates_to_2_pi_sigma_squared():
    h = heatmap(0.3, -0.2)
    total = float(h.sum(1) @ view_grid().row_solid_angle)
    assert h.shape == (HEIGHT, WIDTH)
    assert total == pytest.approx(2 * math.pi * SIG ** 2, rel=2e-3)
    assert h.max() <= 1.0


@pytest.mark.parametrize("half_deg", [12.0, 5.0])
def test_large_facing_square_at_gaze_matches_quadrature(half_deg):
    dist = 1.0
    half = dist * math.tan(math.radians(half_deg))
    res = compute_aoi((1.0, 0.0, 0.0), scene(square("sq", dist, half)))
    ref = quadrature_mean(dist, half, np.array([1.0, 0.0, 0.0]))
    assert res.names == ("a0",)
    # the heatmap samples coverage at pixel centres: a few % on a 10 to 24 px wide square
    assert res.likelihoods[0] == pytest.approx(ref, rel=0.04)
    assert res.visible_fraction[0] == pytest.approx(1.0)


def test_off_centre_gaze_on_square_matches_quadrature():
    dist, half = 1.0, math.tan(math.radians(8.0))
    gaze = az_el_dir(5.0, -3.0)
    res = compute_aoi(gaze, scene(square("sq", dist, half)))
    assert res.likelihoods[0] == pytest.approx(quadrature_mean(dist, half, gaze), rel=0.05)


def test_back_faces_contribute_nothing():
    half = math.tan(math.radians(5.0))
    res = compute_aoi((1.0, 0.0, 0.0), scene(square("sq", 1.0, half, flip=True)))
    assert res.likelihoods[0] == 0.0 and res.visible_fraction[0] == 0.0


def _pixel_box(name, az_deg, el_deg, size_deg=0.8, dist=1.0, kind=KIND_PICKABLE, index=0):
    """A small box (one heatmap pixel) centred on a direction."""
    c = dist * az_el_dir(az_deg, el_deg)
    s = dist * math.radians(size_deg)
    return ObjectDesc(name, kind, index, SHAPE_BOX, (s, s, s), tuple(c), I)


def test_object_at_gaze_is_near_one_and_falls_as_the_gaussian():
    """A one-pixel object: its value is the Gaussian averaged over that pixel (1 deg)."""
    from scipy.integrate import quad

    def box_mean(off_deg):     # mean of exp(-x^2 / 2 sigma^2) over [off - 0.5, off + 0.5] deg
        return quad(lambda x: math.exp(-x * x / (2 * DEFAULT_SIGMA_DEG ** 2)), off_deg - 0.5, off_deg + 0.5)[0]

    sc = scene(_pixel_box("b", 0.5, 0.5))          # (0.5, 0.5) deg is a pixel centre
    an = AoiAnalyzer()
    at = an.analyze(az_el_dir(0.5, 0.5), sc).likelihoods[0]
    assert at == pytest.approx(box_mean(0.0) ** 2, rel=1e-3) and at > 0.97
    for off in (1.0, 2.0, 3.0, 4.0, 6.0):
        expected = box_mean(off) * box_mean(0.0)
        assert expected == pytest.approx(math.exp(-off ** 2 / (2 * DEFAULT_SIGMA_DEG ** 2)), rel=0.08)
        for gaze in (az_el_dir(0.5 + off, 0.5), az_el_dir(0.5, 0.5 - off)):
            assert an.analyze(gaze, sc).likelihoods[0] == pytest.approx(expected, rel=0.01, abs=1e-6)
    assert an.analyze(az_el_dir(30.0, 0.5), sc).likelihoods[0] < 1e-12


def test_occluded_object_gets_nothing_and_partial_occlusion_lowers_visible_fraction():
    half = math.tan(math.radians(4.0))
    back = square("back", 2.0, 2 * half)
    full = ObjectDesc("front", KIND_PICKABLE, 1, SHAPE_BOX, (0.05, 3 * half, 3 * half), (1.0, 0, 0), I)
    res = compute_aoi((1.0, 0.0, 0.0), scene(back, full))
    assert res.likelihoods[0] == 0.0 and res.visible_fraction[0] == 0.0
    assert res.likelihoods[1] > 0.0
    # a box covering the left half (y > 0) of the square
    left = ObjectDesc("front", KIND_PICKABLE, 1, SHAPE_BOX, (0.05, half, 2 * half), (1.0, half / 2, 0), I)
    res = compute_aoi((1.0, 0.0, 0.0), scene(back, left))
    assert res.visible_fraction[0] == pytest.approx(0.5, abs=0.08)


def test_table_occludes_but_is_no_aoi_and_objects_on_it_stay_visible():
    sc = lined_up_scene()
    hidden = ObjectDesc("under", KIND_PICKABLE, 3, SHAPE_CYLINDER, (0.05, 0.05, 0.1), (0.0, 0.3, -0.2), I)
    sc2 = SceneDesc(sc.viewer_position, sc.viewer_quat, sc.objects + (hidden,))
    res = compute_aoi(direction_to(sc2, (0.0, 0.3, -0.2)), sc2)
    assert "table" not in res.object_names
    assert res.likelihoods[res.names.index("a3")] == 0.0
    assert res.visible_fraction[res.names.index("a3")] == 0.0
    assert all(res.visible_fraction[res.names.index(n)] > 0.8 for n in ("a1", "a2", "b0", "b1", "b2", "R"))


def test_out_of_view_and_behind_objects_get_nothing():
    half = math.tan(math.radians(3.0))
    behind = ObjectDesc("behind", KIND_PICKABLE, 0, SHAPE_BOX, (0.1, 0.1, 0.1), (-1.0, 0.0, 0.0), I)
    side = ObjectDesc("side", KIND_PICKABLE, 1, SHAPE_BOX, (0.1, 0.1, 0.1), tuple(az_el_dir(0.0, 70.0)), I)
    res = compute_aoi((1.0, 0.0, 0.0), scene(behind, side, square("sq", 1.0, half, index=2)))
    assert list(res.likelihoods[:2]) == [0.0, 0.0] and list(res.visible_fraction[:2]) == [0.0, 0.0]
    assert res.likelihoods[2] > 0.5


def test_invisible_place_target_gets_a_value_but_does_not_occlude():
    half = math.tan(math.radians(4.0))
    back = square("back", 2.0, half)
    ghost = ObjectDesc("place_0", KIND_PLACE_TARGET, 0, SHAPE_DISK, (0.2, 0.2, 0.01), (1.0, 0, 0),
                       (0.0, 0.7071067811865476, 0.0, 0.7071067811865476), visible=False)
    res = compute_aoi((1.0, 0.0, 0.0), scene(back, ghost))
    assert res.names == ("a0", "b0")
    assert res.visible_fraction[0] == pytest.approx(1.0)
    assert res.likelihoods[1] > 0.03
    # an invisible pickable is not on the screen at all
    gone = ObjectDesc("c", KIND_PICKABLE, 1, SHAPE_BOX, (0.1, 0.1, 0.1), (1.0, 0, 0), I, visible=False)
    res = compute_aoi((1.0, 0.0, 0.0), scene(back, gone))
    assert res.likelihoods[1] == 0.0 and res.visible_fraction[0] == pytest.approx(1.0)


@pytest.mark.parametrize("n,m", [(1, 1), (5, 2), (2, 6)])
def test_any_n_and_m_order_and_the_looked_at_object_wins(n, m):
    sc = lined_up_scene(n=n, m=m, spacing=0.25)
    an = AoiAnalyzer()
    assert an.analyze((1.0, 0.0, 0.0), sc).names == tuple(
        ["a%d" % i for i in range(n)] + ["b%d" % j for j in range(m)] + ["R"])
    for o in sc.objects:
        if o.kind == KIND_STATIC:
            continue
        res = an.analyze(direction_to(sc, o.position), sc)
        assert res.object_names[int(np.argmax(res.likelihoods))] == o.name
        assert np.all((res.likelihoods >= 0) & (res.likelihoods <= 1))


def test_gripper_override_moves_only_R():
    sc = lined_up_scene()
    an = AoiAnalyzer()
    target = (0.0, 0.3, 0.45)                       # above cylinder_1
    before = an.analyze(direction_to(sc, target), sc)
    moved = sc.with_effector_pose(target, I)
    after = an.analyze(direction_to(sc, target), moved)
    r = before.names.index("R")
    assert after.likelihoods[r] > 0.3 > 0.01 > before.likelihoods[r]
    assert sc.positions[-2].tolist() == [0.0, 0.0, 0.35]   # the original scene is untouched
    again = an.analyze(direction_to(sc, target), sc)
    assert np.array_equal(again.likelihoods, before.likelihoods)


def test_gripper_in_front_of_cylinder_occludes_it():
    sc = lined_up_scene()
    cyl = np.array([0.0, 0.3, 0.1])
    eye = sc.viewer_position
    # a gripper box halfway between the eye and the cylinder, on the line of sight
    near = sc.with_effector_pose(eye + 0.5 * (cyl - eye), I)
    res = compute_aoi(direction_to(sc, cyl), near)
    assert res.visible_fraction[res.names.index("a1")] < 0.3
    assert int(np.argmax(res.likelihoods)) == res.names.index("R")


def test_mesh_shape_nonconvex_is_rasterised_without_holes():
    # two overlapping facing squares in one mesh (a non-convex, self-overlapping shape)
    h = math.tan(math.radians(3.0))
    v = np.array([[0, -h, -h], [0, -h, h], [0, h, h], [0, h, -h],
                  [-0.01, -h / 2, -h / 2], [-0.01, -h / 2, 1.5 * h], [-0.01, 1.5 * h, 1.5 * h], [-0.01, 1.5 * h, -h / 2]])
    t = np.array([[0, 1, 2], [0, 2, 3], [4, 5, 6], [4, 6, 7]])
    o = ObjectDesc("m", KIND_EFFECTOR, 0, SHAPE_MESH, (1, 1, 1), (1.0, 0, 0), I, True, v, t)
    res = compute_aoi((1.0, 0.0, 0.0), scene(o))
    assert res.likelihoods[0] > 0.2 and res.visible_fraction[0] == pytest.approx(1.0)


@pytest.mark.parametrize("bad,match", [
    (dict(kind=9), "unknown kind"),
    (dict(shape=7), "unknown shape"),
    (dict(dimensions=(0.05, 0.05, 0.0)), "dimensions"),
    (dict(position=(float("nan"), 0, 0)), "position"),
    (dict(quat=(0, 0, 0, 0)), "orientation"),
])
def test_bad_objects_raise_clear_errors(bad, match):
    kw = dict(name="cyl", kind=KIND_PICKABLE, index=0, shape=SHAPE_CYLINDER, dimensions=(0.05, 0.05, 0.2),
              position=(1.0, 0, 0), quat=I)
    kw.update(bad)
    with pytest.raises(AoiInputError, match="'cyl'.*" + match):
        scene(ObjectDesc(**kw))


@pytest.mark.parametrize("verts,tris,match", [
    ([[0, 0, 0], [0, 1, 0], [0, 2, 0]], [[0, 1, 2]], "degenerate"),
    ([[0, 0, 0], [0, 1, 0], [0, 0, 1]], [[0, 1, 3]], "index 3 outside"),
    ([[0, 0, 0], [0, 1, float("nan")], [0, 0, 1]], [[0, 1, 2]], "non-finite"),
    ([[0, 0, 0], [0, 1, 0]], [[0, 1, 1]], "at least 3"),
    ([[0, 0, 0], [0, 1, 0], [0, 0, 1]], [], "at least one"),
])
def test_degenerate_meshes_raise_clear_errors(verts, tris, match):
    o = ObjectDesc("blob", KIND_PICKABLE, 0, SHAPE_MESH, (1, 1, 1), (1.0, 0, 0), I, True,
                   np.array(verts, float), np.array(tris, int))
    with pytest.raises(AoiInputError, match="'blob'.*" + match):
        compute_aoi((1.0, 0.0, 0.0), scene(o))


def test_duplicate_names_and_aois_and_bad_gaze_raise():
    a = _pixel_box("x", 0, 0)
    with pytest.raises(AoiInputError, match="used twice"):
        scene(a, _pixel_box("x", 5, 0, index=1))
    with pytest.raises(AoiInputError, match="second pickable"):
        scene(a, _pixel_box("y", 5, 0))
    for g in ((float("nan"), 0, 0), (0, 0, 0)):
        with pytest.raises(AoiInputError, match="gaze direction"):
            compute_aoi(g, scene(a))
    with pytest.raises(AoiInputError, match="gripper pose"):
        lined_up_scene().with_effector_pose((0, 0, float("inf")), I)


def test_clip01_is_np_clip_byte_for_byte():
    from gaze_intent_core.aoi.analysis import _clip01
    x = np.array([-0.0, 0.0, -1e-300, 1e-300, 0.5, 1.0, np.nextafter(1.0, 2.0), np.nan, -np.nan,
                  np.inf, -np.inf, -2.0, 5e-324, -5e-324])
    assert _clip01(x).tobytes() == np.clip(x, 0.0, 1.0).tobytes()
