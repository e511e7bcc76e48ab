"""The LSTM heat map (issue 17, seed 001): inputs, shapes, losses, metrics, readout, training,
determinism, model files."""
import json
import math
import zipfile

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from gaze_intent_core.learned import heatmap as hmap  # noqa: E402
from gaze_intent_core.learned.heatmap_train import WindowSet, score, train  # noqa: E402
from gaze_intent_core.learned.inputs import (FEATURES, GAZE_MID_Z, GRID, HISTORY,  # noqa: E402
                                              InputState, cell_centres, gaze_on_table, gaze_points,
                                              to_cells)
from gaze_intent_core.geometry import look_at_matrix, matrix_to_quat  # noqa: E402

torch.set_num_threads(1)


def test_gaze_ray_hits_the_table_where_it_looks():
    eye = np.array([-1.1, 0.0, 0.75])
    target = np.array([0.2, -0.3, 0.0])
    q = matrix_to_quat(look_at_matrix(eye, target))
    # the viewer looks along its +x axis: that direction, rotated into the world, points at target
    R = look_at_matrix(eye, target)
    d_world = (target - eye) / np.linalg.norm(target - eye)
    d_viewer = R.T @ d_world
    x, y = gaze_on_table(d_viewer, eye, q)
    assert (x, y) == pytest.approx((0.2, -0.3), abs=1e-9)
    assert gaze_on_table(R.T @ np.array([0.0, 0.0, 1.0]), eye, q) is None     # looking up
    assert gaze_on_table((0.0, 0.0, 0.0), eye, q) is None                      # invalid sample


def test_gaze_points_on_the_table_and_at_the_cylinders_mid_height():
    # the gaze on a cylinder's body at mid-height: the table point lies beyond it, the mid-height
    # point on its axis
    eye = np.array([-1.1, 0.0, 0.75])
    body = np.array([0.0, 0.25, GAZE_MID_Z])
    R = look_at_matrix(eye, np.array([0.05, 0.0, 0.0]))
    d_viewer = R.T @ ((body - eye) / np.linalg.norm(body - eye))
    x, y, mx, my = gaze_points(d_viewer, eye, matrix_to_quat(R))
    assert (mx, my) == pytest.approx((0.0, 0.25), abs=1e-9)
    s = eye[2] / (eye[2] - GAZE_MID_Z)          # the ray goes on to z = 0
    assert (x, y) == pytest.approx(tuple(eye[:2] + s * (body[:2] - eye[:2])), abs=1e-9)
    assert x > 0.15                               # 17 cm beyond the axis: the reason for mx, my
    assert gaze_points((0.0, 0.0, 0.0), eye, matrix_to_quat(R)) is None


def test_grid_orientation_and_cells():
    c = cell_centres()
    assert c.shape == (GRID, GRID, 2)
    assert c[0, 0, 0] > 0 and c[0, 0, 1] > 0          # row 0 rear (+x), column 0 left (+y)
    assert to_cells(c[3, 5]) == pytest.approx((3.5, 5.5))


def test_input_state_velocity_grasp_lag_and_padding():
    s = InputState(history=4)
    for k in range(10):                       # 0.5 m/s along +x, 90 Hz
        s.on_hand(k / 90.0, (0.5 * k / 90.0, 0.0, 0.1))
    s.on_joy(0.0, False)
    s.on_joy(0.100, True)
    s.on_gaze(0.1, (0.25, -0.325, 0.1, 0.13))
    s.on_gripper(0.1, (0.25, 0.0, 0.2))
    r = s.row(0.12)                           # the press at 0.100 is not yet 50 ms old
    f = dict(zip(FEATURES, r))
    assert f["hand_vx"] == pytest.approx(0.5, rel=1e-5) and f["hand_vy"] == 0
    assert (f["gaze_x"], f["gaze_y"], f["gaze_valid"]) == pytest.approx((0.5, -0.5, 1.0))
    assert (f["gaze_mx"], f["gaze_my"]) == pytest.approx((0.2, 0.2))
    assert f["grasp"] == 0.0 and f["gripper_z"] == pytest.approx(0.2)
    assert dict(zip(FEATURES, s.row(0.16)))["grasp"] == 1.0
    s.on_gaze(0.17, None)                     # invalid: the point is held, the flag drops
    f = dict(zip(FEATURES, s.row(0.17)))
    assert (f["gaze_x"], f["gaze_mx"], f["gaze_valid"]) == pytest.approx((0.5, 0.2, 0.0))
    w = s.window()
    assert w.shape == (4, len(FEATURES)) and np.array_equal(w[0], w[1])   # 3 rows, first repeated


def test_net_shapes_and_heatmap_sums_to_one():
    m = hmap.HeatmapModel("both", seed=1)
    out = m.net(torch.zeros(5, HISTORY, len(m.columns)))
    assert out.shape == (5, GRID, GRID)
    hm = m.predict(np.random.default_rng(0).normal(size=(3, HISTORY, len(FEATURES))))
    assert hm.shape == (3, GRID, GRID) and np.allclose(hm.sum(axis=(1, 2)), 1.0, atol=1e-5)
    assert len(hmap.HeatmapModel("hand").columns) == 6 and len(hmap.HeatmapModel("gaze").columns) == 5


@pytest.mark.parametrize("inputs, hidden, channels, history", [("both", 100, 16, HISTORY), ("hand", 12, 4, 7),
                                                               ("gaze", 5, 2, 1)])
def test_numpy_forward_equals_torch(inputs, hidden, channels, history):
    from gaze_intent_core.learned.heatmap_numpy import NumpyHeatmap

    m = hmap.HeatmapModel(inputs, hidden=hidden, channels=channels, history=history, seed=3)
    with torch.no_grad():              # weights of a trained net's size, not the init's small ones
        for p in m.net.parameters():
            p.mul_(3.0)
    m.net.eval()
    f = NumpyHeatmap.from_model(m)
    w = np.random.default_rng(5).normal(size=(40, history, len(FEATURES))).astype(np.float32)
    with torch.no_grad():
        want = m.net(m.select(w)).reshape(len(w), -1).numpy()
    got = np.stack([f.logits(x) for x in w])
    assert np.abs(want).max() > 1.0 and np.allclose(got, want, rtol=0, atol=1e-5 * np.abs(want).max())
    maps = np.stack([f(x) for x in w])
    assert np.allclose(maps, m.predict(w).reshape(len(w), -1), rtol=0, atol=1e-5)
    assert np.allclose(maps.sum(axis=1), 1.0, atol=1e-5)


def test_labels_and_losses_on_analytic_cases():
    goal = cell_centres()[10, 20]
    y = hmap.gaussian_labels([goal])
    assert y.shape == (1, GRID, GRID) and y.sum() == pytest.approx(1.0, abs=1e-5)
    assert np.unravel_index(y[0].argmax(), y[0].shape) == (10, 20)
    t = torch.from_numpy(y)
    perfect = torch.log(t + 1e-30)
    assert float(hmap.loss_fn(perfect, t, "mse")) == pytest.approx(0.0, abs=1e-6)
    entropy = -float((t * torch.log(t.clamp_min(1e-30))).sum())
    assert float(hmap.loss_fn(perfect, t, "ce")) == pytest.approx(entropy, rel=1e-4)
    flat = torch.zeros(1, GRID, GRID)       # uniform prediction
    assert float(hmap.loss_fn(flat, t, "ce")) == pytest.approx(math.log(GRID * GRID), rel=1e-5)
    n = GRID * GRID
    assert float(hmap.loss_fn(flat, t, "mse")) == pytest.approx(float(((n * (1.0 / n - t)) ** 2).mean()), rel=1e-5)
    with pytest.raises(ValueError, match="loss 'l1'"):
        hmap.loss_fn(flat, t, "l1")


def test_metrics_peak_error_and_kl():
    y = hmap.gaussian_labels([cell_centres()[4, 4], cell_centres()[4, 4]])
    shifted = hmap.gaussian_labels([cell_centres()[4, 7], cell_centres()[7, 8]])
    err = hmap.peak_error_cells(shifted, [cell_centres()[4, 4]] * 2)
    assert err == pytest.approx([3.0, 5.0])
    assert hmap.kl_divergence(y, y) == pytest.approx([0.0, 0.0], abs=1e-6)
    assert (hmap.kl_divergence(y, shifted) > 1.0).all()


def test_candidate_mass_readout_on_synthetic_maps():
    a, b = cell_centres()[5, 5], cell_centres()[20, 20]
    hm = 0.7 * hmap.gaussian_labels([a])[0] + 0.3 * hmap.gaussian_labels([b])[0]
    m = hmap.candidate_mass(hm, [a, b, cell_centres()[5, 22]], [0.05, 0.05, 0.05])
    assert m[0] > m[1] > m[2] and m[0] + m[1] <= 1.0 + 1e-9
    assert m[0] == pytest.approx(0.7 * hmap.candidate_mass(hmap.gaussian_labels([a])[0], [a], [0.05])[0])
    assert m[2] < 1e-6


def _toy_set(n=400, seed=0):
    """Windows whose last row's gaze point is the goal: an easy task a few steps can learn."""
    rng = np.random.default_rng(seed)
    goals = rng.uniform([-0.4, -0.5], [0.4, 0.5], size=(n, 2))
    rows = np.zeros((n * HISTORY, len(FEATURES)), dtype=np.float32)
    rows[:, 0] = np.repeat(goals[:, 0] / 0.5, HISTORY)
    rows[:, 1] = np.repeat(goals[:, 1] / 0.65, HISTORY)
    rows[:, 2] = 1.0
    r = np.arange(n) * HISTORY + HISTORY - 1
    return WindowSet([rows], np.zeros(n, dtype=int), r, goals, np.arange(n), np.zeros(n, dtype=int), np.zeros(n))


@pytest.mark.parametrize("loss", ["mse", "ce"])
def test_tiny_training_lowers_the_loss(loss):
    data = _toy_set()
    m = hmap.HeatmapModel("gaze", hidden=16, channels=8, seed=3)
    err0, kl0 = score(m, data)
    hist = train(m, data, epochs=6, batch=32, lr=5e-3, loss=loss)
    err1, kl1 = score(m, data)
    assert hist[-1] < 0.85 * hist[0]
    assert kl1.mean() < kl0.mean() and err1.mean() < 0.5 * err0.mean()


def _weights(m):
    return {k: v.detach().clone() for k, v in m.net.state_dict().items()}


def test_same_seed_same_weights():
    data = _toy_set(120)
    runs = []
    for seed in (5, 5, 6):
        m = hmap.HeatmapModel("both", hidden=8, channels=4, seed=seed)
        train(m, data, epochs=2, batch=16)
        runs.append(_weights(m))
    assert all(torch.equal(runs[0][k], runs[1][k]) for k in runs[0])
    assert not all(torch.equal(runs[0][k], runs[2][k]) for k in runs[0])


def test_model_file_round_trip(tmp_path):
    m = hmap.HeatmapModel("hand", hidden=12, channels=6, seed=2, meta={"name": "M1", "trained_on": ["op1"]})
    p = str(tmp_path / "m.npz")
    m.save(p)
    back = hmap.HeatmapModel.load(p)
    x = np.random.default_rng(1).normal(size=(4, HISTORY, len(FEATURES)))
    assert np.array_equal(m.predict(x), back.predict(x))
    assert back.inputs == "hand" and back.meta["trained_on"] == ["op1"] and back.model_id == "m.npz"


def _rewrite(src, dst, meta_edit=None, arrays_edit=None):
    with np.load(src, allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files}
    meta = json.loads(bytes(arrays[hmap.META_KEY]).decode())
    if meta_edit:
        meta_edit(meta)
    if arrays_edit:
        arrays_edit(arrays)
    arrays[hmap.META_KEY] = np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8)
    np.savez(dst, **arrays)
    return dst


@pytest.mark.parametrize("edit, field", [
    (dict(meta_edit=lambda m: m.update(format="other")), "format"),
    (dict(meta_edit=lambda m: m.update(grid=32)), "grid"),
    (dict(meta_edit=lambda m: m.update(inputs="nose")), "inputs"),
    (dict(meta_edit=lambda m: m.update(features=["gaze_x"])), "features"),
    (dict(meta_edit=lambda m: m.update(hidden=13)), "lstm.weight_ih_l0"),
    (dict(meta_edit=lambda m: m.update(hidden="12")), "hidden"),
    (dict(arrays_edit=lambda a: a.pop("dense.bias")), "tensors"),
    (dict(arrays_edit=lambda a: a.__setitem__("dense.bias", a["dense.bias"] * np.nan)), "dense.bias"),
    (dict(arrays_edit=lambda a: a.__setitem__("dense.bias", a["dense.bias"].astype(np.float64))), "dense.bias"),
])
def test_bad_model_file_is_refused_naming_file_and_field(tmp_path, edit, field):
    good = str(tmp_path / "good.npz")
    hmap.HeatmapModel("both", hidden=12, channels=6).save(good)
    bad = _rewrite(good, str(tmp_path / "bad.npz"), **edit)
    with pytest.raises(ValueError) as e:
        hmap.HeatmapModel.load(bad)
    assert "bad.npz" in str(e.value) and field in str(e.value)


def test_unreadable_and_pickled_files_are_refused(tmp_path):
    p = tmp_path / "junk.npz"
    p.write_bytes(b"not a zip")
    with pytest.raises(ValueError, match="junk.npz: not a readable"):
        hmap.HeatmapModel.load(str(p))
    q = str(tmp_path / "pickled.npz")
    np.savez(q, **{hmap.META_KEY: np.array([{"format": hmap.FORMAT}], dtype=object)})
    with pytest.raises(ValueError, match="pickled.npz"):
        hmap.HeatmapModel.load(q)
    with zipfile.ZipFile(str(tmp_path / "nometa.npz"), "w") as z:
        z.writestr("x.npy", b"")
    with pytest.raises(ValueError, match="nometa.npz"):
        hmap.HeatmapModel.load(str(tmp_path / "nometa.npz"))
    with pytest.raises(FileNotFoundError, match="missing.npz"):
        hmap.HeatmapModel.load(str(tmp_path / "missing.npz"))


def test_readout_gates_by_grasp_state_and_thresholds():
    from gaze_intent_core.learned.heatmap_estimator import masks_of, readout

    pick = [[0.3, 0.25, 0.05], [0.0, 0.25, 0.05]]
    place = [[0.0, -0.25, 0.06]]
    masks = masks_of(pick, place)
    at_pick1 = hmap.gaussian_labels([(0.0, 0.25)])[0]
    at_place = hmap.gaussian_labels([(0.0, -0.25)])[0]
    half = 0.5 * at_pick1 + 0.5 * at_place
    mass, winner = readout(at_pick1, False, 2, masks, 0.5)
    assert winner == 1 and mass[1] > 0.8 and mass[2] == 0.0
    assert readout(at_pick1, True, 2, masks, 0.5)[1] == -1          # grasping: pick candidates get 0
    assert readout(at_place, True, 2, masks, 0.5)[1] == 2
    assert readout(half, False, 2, masks, 0.5)[1] == -1              # under half the mass: no prediction
    assert readout(half, False, 2, masks, 0.3)[1] == 1
    masses, winners = readout(np.stack([at_pick1, at_place]), [False, True], 2, masks, 0.5)
    assert masses.shape == (2, 3) and list(winners) == [1, 2]
