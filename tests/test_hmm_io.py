"""Model files: round trips, no pickle, and every malformed file naming file and field."""

import io
import json
import zipfile

import numpy as np
import pytest

from gaze_intent_core.hmm import GaussianHMM, ModelBank, ModelFileError, SlidingWindowScorer


def fitted(seed, cov_type="diag", k=3, d=2):
    rng = np.random.default_rng(seed)
    return GaussianHMM(k, cov_type, n_iter=5, random_state=seed).fit(rng.random((120, d)), [60, 60])


@pytest.fixture
def bank_file(tmp_path):
    bank = ModelBank({"pick_0": fitted(0), "pick_1": fitted(1, "full")},
                     feature_names=("aoi_a0", "grasp"), window_s=0.9, metadata={"rate_hz": 100})
    path = tmp_path / "naive.npz"
    bank.save(path)
    return path


def members(path):
    with zipfile.ZipFile(path) as zf:
        return {name: zf.read(name) for name in zf.namelist()}


def write(path, files):
    with zipfile.ZipFile(path, "w") as zf:
        for name, data in files.items():
            zf.writestr(name, data)


def npy(arr, allow_pickle=False):
    buf = io.BytesIO()
    np.lib.format.write_array(buf, np.asarray(arr), allow_pickle=allow_pickle)
    return buf.getvalue()


def tampered(path, change):
    """A copy of the file at path after change(members_dict, metadata_dict)."""
    files = members(path)
    meta = json.loads(files["metadata.json"])
    change(files, meta)
    if "metadata.json" in files:
        files["metadata.json"] = json.dumps(meta)
    bad = path.with_name("bad.npz")
    write(bad, files)
    return bad


@pytest.mark.parametrize("cov_type", ["spherical", "diag", "full", "tied"])
def test_single_model_round_trip_is_exact(tmp_path, cov_type):
    m = fitted(2, cov_type)
    path = tmp_path / "m.npz"
    m.save(path, feature_names=["x", "y"], window_s=1.3)
    back = GaussianHMM.load(path)
    assert back.covariance_type == cov_type
    for name in ("startprob_", "transmat_", "means_", "_covars_"):
        np.testing.assert_array_equal(getattr(back, name), getattr(m, name))
    X = np.random.default_rng(3).random((20, 2))
    assert back.score(X) == pytest.approx(m.score(X), rel=1e-14)
    assert not list(tmp_path.glob("*.tmp"))


def test_bank_round_trip_and_scorer(bank_file):
    bank = ModelBank.load(bank_file)
    assert list(bank.models) == ["pick_0", "pick_1"]
    assert bank.feature_names == ("aoi_a0", "grasp") and bank.window_s == 0.9
    assert bank.metadata == {"rate_hz": 100}
    scorer = bank.scorer(5)
    assert isinstance(scorer, SlidingWindowScorer) and scorer.names == ["pick_0", "pick_1"]
    x = np.array([0.2, 1.0])
    np.testing.assert_allclose(scorer.update(x), [m.score(x[None]) for m in bank.models.values()])


def test_file_is_plain_npy_and_json(bank_file):
    files = members(bank_file)
    meta = json.loads(files.pop("metadata.json"))
    assert meta["format"] == "gaze_intent_nodes.hmm" and meta["format_version"] == 1
    assert meta["models"]["pick_1"] == {"covariance_type": "full", "n_components": 3,
                                        "n_features": 2, "min_covar": 0.001}
    assert sorted(files) == sorted(f"{n}/{f}.npy" for n in ("pick_0", "pick_1")
                                   for f in ("startprob_", "transmat_", "means_", "covars_"))
    for data in files.values():
        arr = np.lib.format.read_array(io.BytesIO(data), allow_pickle=False)
        assert arr.dtype == np.float64


def bad_cases():
    def drop(name):
        return lambda files, meta: files.pop(name)

    def put(name, arr, allow_pickle=False):
        return lambda files, meta: files.__setitem__(name, npy(arr, allow_pickle))

    def meta_edit(fn):
        return lambda files, meta: fn(meta)

    tm = np.full((3, 3), 1 / 3)
    row_off = tm.copy()
    row_off[2] = [0.5, 0.2, 0.2]
    row_zero = tm.copy()
    row_zero[1] = 0.0
    means_nan = np.zeros((3, 2))
    means_nan[2, 1] = np.nan
    not_pd = np.tile(np.eye(2), (3, 1, 1))
    not_pd[1] = [[1.0, 2.0], [2.0, 1.0]]
    return [
        ("missing field", drop("pick_0/transmat_.npy"), "pick_0/transmat_ is missing"),
        ("wrong shape", put("pick_0/transmat_.npy", np.full((3, 2), 0.5)),
         r"pick_0/transmat_ has shape \(3, 2\), expected \(3, 3\)"),
        ("NaN", put("pick_0/means_.npy", means_nan), r"pick_0/means_\[2, 1\] is nan"),
        ("row not summing to 1", put("pick_0/transmat_.npy", row_off), "pick_0/transmat_ row 2 sums to 0.9"),
        ("row summing to 0", put("pick_0/transmat_.npy", row_zero),
         r"pick_0/transmat_\[1, 0\] = 0.0|pick_0/transmat_ row 1 sums to 0.0"),
        ("negative variance", put("pick_0/covars_.npy", -np.ones((3, 2))),
         r"pick_0/covars_\[0, 0\] = -1.0 is not positive"),
        ("covariance not positive definite", put("pick_1/covars_.npy", not_pd),
         "pick_1/covars_ state 1 is not positive definite"),
        ("string array", put("pick_0/means_.npy", np.array([["a", "b"]] * 3)),
         "pick_0/means_ has dtype <U1, expected floating point"),
        ("pickled object array", put("pick_0/means_.npy", np.array([None] * 3, dtype=object), True),
         "pick_0/means_ cannot be read without pickle"),
        ("unexpected member", put("pick_0/extra_.npy", np.zeros(3)), "unexpected member 'pick_0/extra_'"),
        ("missing metadata", drop("metadata.json"), "metadata.json is missing"),
        ("wrong format", meta_edit(lambda m: m.update(format="other")), "format is 'other'"),
        ("future version", meta_edit(lambda m: m.update(format_version=2)), "format_version 2 is not supported"),
        ("no models", meta_edit(lambda m: m.update(models={})), "models is missing or empty"),
        ("model spec without covariance_type", meta_edit(lambda m: m["models"]["pick_0"].pop("covariance_type")),
         "models.pick_0.covariance_type is missing"),
        ("bad covariance_type", meta_edit(lambda m: m["models"]["pick_0"].update(covariance_type="cube")),
         "models.pick_0: covariance_type must be one of"),
        ("n_features disagrees", meta_edit(lambda m: m["models"]["pick_0"].update(n_features=3)),
         r"pick_0/means_ has shape \(3, 2\), expected \(3, 3\)"),
        ("feature names disagree", meta_edit(lambda m: m.update(feature_names=["a", "b", "c"])),
         "feature_names has 3 names but the models have 2 features"),
        ("bad window", meta_edit(lambda m: m.update(window_s=-1)), "window_s must be a positive number"),
    ]


@pytest.mark.parametrize("change, message", [c[1:] for c in bad_cases()], ids=[c[0] for c in bad_cases()])
def test_bad_file_names_file_and_field(bank_file, change, message):
    bad = tampered(bank_file, change)
    with pytest.raises(ModelFileError, match=message) as err:
        ModelBank.load(bad)
    assert str(err.value).startswith(f"model file {bad}: ")
    assert err.value.path == str(bad)


def test_metadata_that_is_not_json(bank_file):
    files = members(bank_file)
    files["metadata.json"] = b"{not json"
    bad = bank_file.with_name("bad.npz")
    write(bad, files)
    with pytest.raises(ModelFileError, match=f"model file {bad}: metadata.json is not valid JSON"):
        ModelBank.load(bad)


def test_not_an_archive(tmp_path):
    text = tmp_path / "model.npz"
    text.write_text("hello")
    with pytest.raises(ModelFileError, match=f"model file {text}: not a readable .npz archive"):
        ModelBank.load(text)
    with pytest.raises(ModelFileError, match="no such file"):
        ModelBank.load(tmp_path / "missing.npz")
    single = tmp_path / "array.npy"
    np.save(single, np.zeros(3))
    with pytest.raises(ModelFileError, match="single array"):
        ModelBank.load(single)


def test_single_model_load_refuses_a_bank(bank_file):
    with pytest.raises(ModelFileError, match=r"holds 2 models \(pick_0, pick_1\)"):
        GaussianHMM.load(bank_file)


def test_bank_is_checked_when_built():
    with pytest.raises(ValueError, match="different n_features"):
        ModelBank({"a": fitted(0, d=2), "b": fitted(1, d=3)})
    with pytest.raises(ValueError, match="model 'a': GaussianHMM is not fitted"):
        ModelBank({"a": GaussianHMM(2)})
    with pytest.raises(ValueError, match="without '/'"):
        ModelBank({"a/b": fitted(0)})
    with pytest.raises(ValueError, match="not JSON-serialisable"):
        ModelBank({"a": fitted(0)}, metadata={"x": np.zeros(2)})


def damaged_member(path, member, offset=None):
    """A copy of the archive at `path` with one byte of `member`'s compressed data flipped."""
    data = bytearray(path.read_bytes())
    with zipfile.ZipFile(path) as zf:
        info = zf.getinfo(member)
    # the local header: 30 bytes, then the name and its own extra field (lengths at 26 and 28)
    h = info.header_offset
    start = h + 30 + int.from_bytes(data[h + 26:h + 28], "little") + int.from_bytes(data[h + 28:h + 30], "little")
    data[start + (info.compress_size // 2 if offset is None else offset)] ^= 0xFF
    bad = path.with_name("damaged.npz")
    bad.write_bytes(bytes(data))
    return bad


@pytest.mark.parametrize("member", ["metadata.json", "pick_0/transmat_.npy", "pick_1/covars_.npy"])
def test_damaged_member_names_file_and_member(bank_file, member):
    # the probe of issue 14: a damaged deflated member raised an uncaught zlib.error (or BadZipFile)
    bad = damaged_member(bank_file, member)
    with pytest.raises(ModelFileError) as err:
        ModelBank.load(bad)
    key = member[:-4] if member.endswith(".npy") else member
    assert str(err.value).startswith(f"model file {bad}: {key} is damaged (")
    assert "\n" not in str(err.value)


def test_random_bytes_and_truncations(bank_file, tmp_path):
    rnd = tmp_path / "random.npz"
    rnd.write_bytes(np.random.default_rng(0).bytes(3000))
    with pytest.raises(ModelFileError, match=f"model file {rnd}: not a readable .npz archive"):
        ModelBank.load(rnd)
    data = bank_file.read_bytes()
    for n in (0, 10, len(data) // 2, len(data) - 1):
        cut = tmp_path / ("cut%d.npz" % n)
        cut.write_bytes(data[:n])
        with pytest.raises(ModelFileError, match=f"model file {cut}: not a readable .npz archive"):
            ModelBank.load(cut)


def test_any_flipped_byte_loads_or_names_the_file(bank_file, tmp_path):
    """Every damage a byte flip can do (headers, directory, deflate data, .npy headers, JSON)
    is a ModelFileError naming the file on one line, or harmless (time stamps, spare fields)."""
    data = bank_file.read_bytes()
    bad = tmp_path / "flipped.npz"
    refused = 0
    for pos in range(0, len(data), 3):
        b = bytearray(data)
        b[pos] ^= 0xFF
        bad.write_bytes(bytes(b))
        try:
            ModelBank.load(bad)
        except ModelFileError as e:
            assert str(e).startswith(f"model file {bad}: ") and "\n" not in str(e), str(e)
            refused += 1
    assert refused > len(data) // 6
