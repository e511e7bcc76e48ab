"""Gaze MDN (imitation.mdn): output shapes, the mixture likelihood on analytic cases, the
saliency metrics on known maps, model files without pickle, fixed seeds."""
import io
import json
import zipfile

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from gaze_intent_core.imitation import metrics as sm  # noqa: E402
from gaze_intent_core.imitation import modelfile  # noqa: E402
from gaze_intent_core.imitation.mdn import (GazeMDN, GazeRegressor, NetConfig, mixture_density_map,  # noqa: E402
                                             mixture_log_prob, to_normalised, to_pixels)


@pytest.fixture(autouse=True)
def one_thread():
    n = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(n)


def images(n, seed=0):
    return torch.as_tensor(np.random.default_rng(seed).integers(0, 256, (n, 120, 160, 3), dtype=np.uint8))


def test_output_shapes_and_ranges():
    mdn = GazeMDN(NetConfig())
    mu, log_sigma, rho, log_w = mdn(images(3))
    assert mu.shape == (3, 2, 2) and log_sigma.shape == (3, 2, 2) and rho.shape == (3, 2) and log_w.shape == (3, 2)
    assert (rho.abs() < 1).all()
    assert torch.allclose(log_w.exp().sum(dim=1), torch.ones(3))
    assert GazeRegressor(NetConfig())(images(3)).shape == (3, 2)
    three = GazeMDN(NetConfig(components=3))(images(2))
    assert three[0].shape == (2, 3, 2)


def _bivariate_logpdf(x, mu, sd, rho):
    cov = np.array([[sd[0] ** 2, rho * sd[0] * sd[1]], [rho * sd[0] * sd[1], sd[1] ** 2]])
    d = x - mu
    return float(-np.log(2 * np.pi) - 0.5 * np.log(np.linalg.det(cov)) - 0.5 * d @ np.linalg.solve(cov, d))


def test_mixture_log_prob_matches_the_bivariate_normal_and_the_mixture():
    mu = np.array([[0.1, -0.2], [-0.5, 0.4]])
    sd = np.array([[0.2, 0.1], [0.3, 0.25]])
    rho = np.array([0.6, -0.3])
    w = np.array([0.7, 0.3])
    x = np.array([[0.15, -0.1], [-0.4, 0.2], [0.0, 0.0]])
    T = lambda a: torch.as_tensor(a, dtype=torch.float64)  # noqa: E731
    got = mixture_log_prob(T(x), T(np.repeat(mu[None], 3, 0)), T(np.log(np.repeat(sd[None], 3, 0))),
                           T(np.repeat(rho[None], 3, 0)), T(np.log(np.repeat(w[None], 3, 0)))).numpy()
    want = [np.log(sum(w[k] * np.exp(_bivariate_logpdf(xi, mu[k], sd[k], rho[k])) for k in range(2))) for xi in x]
    assert got == pytest.approx(want, abs=1e-10)
    # one component of weight ~1 and no correlation: the product of two univariate normals
    one = mixture_log_prob(T(x[:1]), T(mu[None]), T(np.log(sd[None])), T([[0.0, 0.0]]), T(np.log([[1 - 1e-12, 1e-12]])))
    uni = sum(-0.5 * np.log(2 * np.pi) - np.log(sd[0][i]) - 0.5 * ((x[0][i] - mu[0][i]) / sd[0][i]) ** 2 for i in range(2))
    assert float(one) == pytest.approx(uni, abs=1e-9)


def test_density_map_integrates_to_one_and_peaks_at_the_mean():
    mu = np.array([[0.2, -0.1], [-0.5, 0.3]])
    ls = np.log(np.array([[0.08, 0.1], [0.1, 0.05]]))
    m = mixture_density_map(mu, ls, np.array([0.3, 0.0]), np.log([0.8, 0.2]), 160, 120)
    assert m.shape == (120, 160)
    assert m.sum() * (2 / 160) * (2 / 120) == pytest.approx(1.0, abs=1e-3)
    v, u = np.unravel_index(np.argmax(m), m.shape)
    assert np.allclose(to_normalised([u + 0.5, v + 0.5], 160, 120), mu[0], atol=0.02)
    assert np.allclose(to_pixels(to_normalised([[3.0, 4.0]], 160, 120), 160, 120), [[3.0, 4.0]])


def test_saliency_metrics_on_known_maps():
    shape = (60, 80)
    rng = np.random.default_rng(1)
    points = np.array([20.0, 30.0]) + rng.normal(0, 2.0, (20, 2))
    perfect = sm.fixation_density(points, shape, 2.0)
    uniform = np.ones(shape)
    shifted = np.roll(perfect, 25, axis=1)
    p, u, s = (sm.all_metrics(m, points, 2.0) for m in (perfect, uniform, shifted))
    assert p["CC"] == pytest.approx(1.0) and p["SIM"] == pytest.approx(1.0) and p["KL"] == pytest.approx(0.0, abs=1e-9)
    assert p["AUC-Judd"] > 0.97 and p["NSS"] > 5.0
    assert u["AUC-Judd"] == pytest.approx(0.5) and u["NSS"] == 0.0 and u["CC"] == 0.0
    assert u["SIM"] == pytest.approx(np.minimum(perfect, 1.0 / perfect.size).sum())
    assert u["KL"] == pytest.approx(float((perfect * np.log(sm.EPS + perfect * perfect.size)).sum()), rel=1e-6)
    # shifted away from the gaze: worse than the perfect map on every metric, and than uniform on most
    for k in sm.METRICS:
        assert (s[k] < p[k]) if sm.HIGHER_IS_BETTER[k] else (s[k] > p[k]), k
    assert s["AUC-Judd"] < 0.5 and s["NSS"] < 0 and s["KL"] > u["KL"]
    # AUC-Judd of a map that ranks the fixated pixels above everything else is 1 (up to the curve's last step)
    fix = sm.fixation_map(points, shape)
    assert sm.auc_judd(fix.astype(float), fix) > 0.99
    with pytest.raises(ValueError, match="finite 2-D"):
        sm.nss(np.full(shape, np.nan), fix)


def test_model_file_round_trip_and_bad_files_name_the_field(tmp_path):
    net = GazeMDN(NetConfig())
    path = tmp_path / "mdn.npz"
    modelfile.save(path, net, {"note": "x"})
    back, meta = modelfile.load(path, kind="mdn")
    assert meta == {"note": "x"}
    x = images(2)
    for a, b in zip(net.eval()(x), back(x)):
        assert torch.equal(a, b)
    with zipfile.ZipFile(path) as zf:
        members = {n: zf.read(n) for n in zf.namelist()}
    assert not any(b"pickle" in v[:200] for v in members.values())

    def variant(name, change):
        m = dict(members)
        change(m)
        p = tmp_path / name
        with zipfile.ZipFile(p, "w") as zf:
            for k, v in m.items():
                zf.writestr(k, v)
        return p

    def meta_with(**kw):
        d = json.loads(members["metadata.json"])
        d.update(kw)
        return lambda m: m.__setitem__("metadata.json", json.dumps(d))

    def npy(a, allow_pickle=False):
        buf = io.BytesIO()
        np.lib.format.write_array(buf, a, allow_pickle=allow_pickle)
        return buf.getvalue()

    cases = [
        (variant("missing.npz", lambda m: m.pop("fc1.weight.npy")), "fc1.weight: missing"),
        (variant("shape.npz", lambda m: m.__setitem__("fc1.weight.npy", npy(np.zeros((3, 3), np.float32)))),
         "fc1.weight: shape"),
        (variant("nan.npz", lambda m: m.__setitem__("fc2.bias.npy", npy(np.full(12, np.nan, np.float32)))),
         "fc2.bias: not finite"),
        (variant("pickled.npz", lambda m: m.__setitem__("fc2.bias.npy", npy(np.array([{}] * 12, object), True))),
         "fc2.bias: "),
        (variant("kind.npz", meta_with(kind="banana")), "kind: 'banana' is not one of"),
        (variant("format.npz", meta_with(format="other")), "format: expected"),
        (variant("config.npz", meta_with(config={"width": 160})), "config: "),
    ]
    for p, text in cases:
        with pytest.raises(modelfile.ModelFileError, match="model file %s: %s" % (p, text)):
            modelfile.load(p)
    with pytest.raises(modelfile.ModelFileError, match="kind: expected 'regression', got 'mdn'"):
        modelfile.load(path, kind="regression")
    (tmp_path / "junk.npz").write_bytes(b"not a zip")
    with pytest.raises(modelfile.ModelFileError, match="cannot be read as an npz"):
        modelfile.load(tmp_path / "junk.npz")


class _Sample:
    def __init__(self, jpeg, gaze):
        self.jpeg, self.gaze = jpeg, gaze


def _dot_samples(n, seed):
    """Synthetic images with a bright dot; the gaze on the dot."""
    from gaze_intent_core.imitation.camera import encode_jpeg

    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        img = np.full((120, 160, 3), 60, np.uint8)
        u, v = rng.uniform(20, 140), rng.uniform(20, 100)
        img[int(v) - 6:int(v) + 6, int(u) - 6:int(u) + 6] = 250
        out.append(_Sample(encode_jpeg(img, 95), np.array([u, v])))
    return out


@pytest.mark.slow
def test_same_seed_same_weights_and_training_lowers_the_loss():
    from gaze_intent_experiments.imitation.train_mdn import train_net

    samples = _dot_samples(32, 3)
    losses = []
    nets = []
    for _ in range(2):
        torch.manual_seed(123)            # the network's initial weights
        net = GazeMDN(NetConfig())
        nets.append(train_net(net, samples, 160, 120, epochs=3, seed=5, log=lambda s: losses.append(float(
            s.split("loss")[1].split()[0]))))
    for a, b in zip(nets[0].state_dict().values(), nets[1].state_dict().values()):
        assert torch.equal(a, b)
    assert losses[:3] == losses[3:] and losses[2] < losses[0]
