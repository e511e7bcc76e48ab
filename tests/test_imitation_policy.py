"""Gaze-cropped policy (imitation.policy): crop geometry at the image borders, the baseline's
whole view, output shapes, and that the policy's loss never reaches the MDN."""
import numpy as np
import pytest

torch = pytest.importorskip("torch")

from gaze_intent_core.imitation.policy import (GazePolicy, ImagePolicy, PolicyConfig, crop_boxes,  # noqa: E402
                                                crops, gaze_points, policy_inputs, whole_view)


def test_crops_are_centred_inside_and_shifted_in_at_the_borders():
    w, h, c = 160, 120, 25
    pts = np.array([[80.0, 60.0], [0.0, 0.0], [159.9, 119.9], [-30.0, 60.0], [200.0, -5.0], [np.nan, 3.0],
                    [12.0, 60.0]])
    boxes = crop_boxes(pts, w, h, c)
    assert boxes.tolist() == [[68, 48], [0, 0], [135, 95], [0, 48], [135, 0], [68, 48], [0, 48]]
    assert ((boxes >= 0) & (boxes + c <= [w, h])).all()
    img = np.arange(h * w * 3, dtype=np.int64).reshape(h, w, 3).astype(np.uint32)
    out, centres = crops(img, pts[:3], c)
    assert out.shape == (3, c, c, 3)
    assert np.array_equal(out[1], img[:c, :c]) and np.array_equal(out[2], img[h - c:, w - c:])
    assert centres.tolist() == [[80.5, 60.5], [12.5, 12.5], [147.5, 107.5]]
    with pytest.raises(ValueError, match="does not fit"):
        crops(img[:20], pts[:1], c)


def test_whole_view_and_inputs_of_both_policies():
    img = np.random.default_rng(0).integers(0, 256, (120, 160, 3), dtype=np.uint8)
    small, centre = whole_view(img, 25)
    assert small.shape == (1, 25, 33, 3) and centre.tolist() == [[80.0, 60.0]]
    v, c, p = policy_inputs(PolicyConfig(), img, [[10.0, 10.0], [150.0, 100.0]], [0.1, 0.2, 0.3, 1.0])
    assert v.shape == (2, 25, 25, 3) and c.shape == (2, 2) and p.shape == (4,)
    v1, c1, _ = policy_inputs(PolicyConfig(views=1), img, [[10.0, 10.0]], [0, 0, 0, 0])
    assert v1.shape == (1, 25, 33, 3) and np.allclose(c1, 0.0)
    vel, grasp = GazePolicy(PolicyConfig())(torch.as_tensor(v[None]), torch.as_tensor(c[None]),
                                              torch.as_tensor(p[None]))
    assert vel.shape == (1, 3) and grasp.shape == (1,)
    vel, grasp = ImagePolicy(PolicyConfig(views=1))(torch.as_tensor(v1[None]), torch.as_tensor(c1[None]),
                                                      torch.zeros(1, 4))
    assert vel.shape == (1, 3)


def test_the_policy_loss_never_reaches_the_mdn():
    from gaze_intent_core.imitation.mdn import GazeMDN, NetConfig

    torch.manual_seed(0)
    mdn, pol = GazeMDN(NetConfig()), GazePolicy(PolicyConfig())
    img = np.random.default_rng(1).integers(0, 256, (2, 120, 160, 3), dtype=np.uint8)
    g = gaze_points(mdn, img)
    assert g.shape == (2, 2, 2) and isinstance(g, np.ndarray)
    batch = [policy_inputs(pol.cfg, img[i], g[i], [0, 0, 0, 0]) for i in range(2)]
    v, c, p = (torch.as_tensor(np.stack(x)) for x in zip(*batch))
    vel, grasp = pol(v, c, p)
    (vel.sum() + grasp.sum()).backward()
    assert all(q.grad is None for q in mdn.parameters())
    assert any(q.grad is not None and q.grad.abs().sum() > 0 for q in pol.parameters())


def test_keypose_follower_goes_up_across_and_down_and_grasps_on_arrival():
    from gaze_intent_core.imitation.control import Follower
    from gaze_intent_core.imitation.policy import POS_SCALE

    cfg = PolicyConfig(action="keypose")
    f = Follower(cfg, [-0.4, 0.0, 0.30], [-0.6, -0.7, 0.005], [0.6, 0.7, 0.6])
    goal = np.array([0.0, 0.25, 0.12])
    f.plan(0.0, f.cmd, goal / POS_SCALE, 5.0)
    path = [f.command(0.01 * k, 0.01, tcp=f.cmd)[0] for k in range(1, 600)]
    z = np.array([p[2] for p in path])
    assert z.max() > f.hover_z - 0.01 and np.allclose(path[-1], goal)
    first_over = next(i for i, p in enumerate(path) if np.linalg.norm(p[:2] - goal[:2]) < 0.02)
    assert z[first_over] > f.hover_z - 0.02                  # across at the hover, then down
    assert f.grasp                                           # closed on arrival


def test_keypose_follower_holds_after_the_press_and_keeps_the_keypose_it_goes_down_to():
    from gaze_intent_core.imitation.control import Follower
    from gaze_intent_core.imitation.policy import POS_SCALE

    f = Follower(PolicyConfig(action="keypose"), [-0.4, 0.0, 0.30], [-0.6, -0.7, 0.005],
                 [0.6, 0.7, 0.6], dwell_s=0.5)
    goal, other = np.array([0.0, 0.25, 0.12]), np.array([0.3, 0.25, 0.12])
    f.plan(0.0, f.cmd, goal / POS_SCALE, 5.0)
    t = 0.0
    while f.cmd[2] > 0.3 or np.linalg.norm(f.cmd[:2] - goal[:2]) > 0.01:      # over it, going down
        t += 0.01
        f.command(t, 0.01, tcp=f.cmd)
    f.plan(t, f.cmd, other / POS_SCALE, 5.0)                 # a jump to another candidate: kept
    assert np.allclose(f.target, goal)
    f.plan(t, f.cmd, (goal + [0.01, 0.0, 0.0]) / POS_SCALE, 5.0)   # a small correction: taken
    assert np.allclose(f.target, goal + [0.01, 0.0, 0.0])
    while not f.grasp:
        t += 0.01
        f.command(t, 0.01, tcp=f.cmd)
    pressed_at = f.cmd.copy()
    f.plan(t, f.cmd, other / POS_SCALE, -5.0)                # the next keypose: the release
    held = [f.command(t + 0.01 * k, 0.01, tcp=f.cmd)[0] for k in range(1, 40)]
    assert all(np.allclose(p, pressed_at) for p in held)     # the fingers close before it moves
    moved = [f.command(t + 0.4 + 0.01 * k, 0.01, tcp=f.cmd)[0] for k in range(1, 40)]
    assert moved[-1][2] > pressed_at[2] + 0.05               # then up toward the next keypose


def _fit(cfg, targets, steps=400):
    """Fit one free motion output to the targets (the same input for all) by the head's loss,
    from the output bias a network starts with (init_head)."""
    from gaze_intent_core.imitation.policy import head_loss, init_head

    torch.set_num_threads(1)
    torch.manual_seed(0)
    net = GazePolicy(cfg)
    init_head(net, targets, seed=0)
    out = net.fc2.bias.detach()[None, :-1].clone().requires_grad_(True)
    opt = torch.optim.Adam([out], lr=0.05)
    tgt = torch.as_tensor(targets, dtype=torch.float32)
    for _ in range(steps):
        loss = head_loss(cfg, out.expand(len(tgt), -1), tgt)
        opt.zero_grad()
        loss.backward()
        opt.step()
    return out.detach().numpy()[0]


@pytest.mark.parametrize("head", ["regress", "mdn", "grid"])
def test_a_keypose_head_names_one_of_two_candidates_or_averages_them(head):
    """Two keyposes for the same input, 40 % near A and 60 % near B (5 mm scatter): the squared
    error lands between them, the mixture and the grid name B (the more frequent)."""
    from gaze_intent_core.imitation.policy import POS_SCALE, keypose_of

    cfg = PolicyConfig(action="keypose", head=head, components=3 if head == "mdn" else 1)
    a, b = np.array([0.0, 0.25, 0.12]), np.array([-0.3, 0.25, 0.12])
    pts = np.array([a] * 8 + [b] * 12) + np.random.default_rng(0).normal(0, 0.005, (20, 3))
    got = keypose_of(cfg, _fit(cfg, pts / POS_SCALE))
    if head == "regress":
        assert np.linalg.norm(got - (0.4 * a + 0.6 * b)) < 0.01
    else:
        assert np.linalg.norm(got - b) < 0.01


def test_mixture_loss_is_the_gaussian_nll_and_the_grid_cells_tile_the_table():
    import math

    from gaze_intent_core.imitation.policy import grid_cells, grid_centres, head_loss, keypose_of

    cfg = PolicyConfig(action="keypose", head="mdn", components=2)
    out = torch.zeros(1, cfg.outputs)
    out[0, 2:5] = torch.tensor([0.1, 0.2, 0.3])              # component 0's mean
    out[0, 8:11] = 10.0                                      # its sds: softplus(10) + MIN_SD
    out[0, 11:14] = -10.0                                    # component 1: sharp, at 0
    sd = math.log1p(math.exp(10.0)) + 0.005
    # the target at component 0's mean, where component 1's density is ~0: weight 1/2
    want = 3 * (math.log(sd) + 0.5 * math.log(2 * math.pi)) + math.log(2.0)
    nll = float(head_loss(cfg, out, torch.tensor([[0.1, 0.2, 0.3]])))
    assert abs(nll - want) < 1e-3
    out[0, 0] = 5.0                                          # component 0 the likely one
    assert np.allclose(keypose_of(cfg, out[0].numpy()), [0.03, 0.06, 0.09], atol=1e-6)
    g = PolicyConfig(action="keypose", head="grid")
    xy = np.array([[-0.6, -0.7], [0.01, 0.26], [0.59, 0.69], [5.0, -5.0]])
    cells = grid_cells(g, xy)
    assert cells.tolist() == [0, 12 * 28 + 19, 24 * 28 - 1, 23 * 28]
    assert np.allclose(grid_centres(g, cells[1:2]), [[0.025, 0.275]])
    with pytest.raises(ValueError, match="head"):
        PolicyConfig(action="velocity", head="grid")


def test_the_grid_reads_a_keypose_on_a_cell_corner_from_its_four_cells():
    """Four cells around a corner at 0.175 each beat a lone cell at 0.3 (an argmax would take
    the lone one), and their offsets, averaged by probability, give the corner."""
    from gaze_intent_core.imitation.policy import POS_SCALE, grid_centres, keypose_of

    cfg = PolicyConfig(action="keypose", head="grid")
    n = cfg.grid_n[0] * cfg.grid_n[1]
    corner = np.array([0.0, 0.25])                             # x on the 12th, y the 19th line
    four = [11 * 28 + 18, 11 * 28 + 19, 12 * 28 + 18, 12 * 28 + 19]
    lone = 4 * 28 + 5
    p = np.full(n, 1e-6)
    p[four], p[lone] = 0.175, 0.3
    out = np.zeros(4 * n)
    out[:n] = np.log(p)
    offs = out[n:].reshape(n, 3)
    offs[:, 2] = 0.14 / POS_SCALE
    offs[four, :2] = (corner - grid_centres(cfg, four)) / cfg.grid_cell
    assert np.allclose(keypose_of(cfg, out), [0.0, 0.25, 0.14], atol=1e-5)
