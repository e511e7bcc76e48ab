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
