"""Model files: named GaussianHMMs and their shared metadata in one .npz.

One format for one model and for a bank: the estimator loads its six naive
models (or the two semantic ones) with the feature names and window they
were trained for from one file, so these cannot drift apart. Arrays are
exact float64 ``.npy`` members, read with ``np.load(allow_pickle=False)``;
the metadata is a plain JSON member (``unzip -p naive.npz metadata.json``).

Layout of the zip archive::

    metadata.json           {"format": "gaze_intent_nodes.hmm", "format_version": 1,
                             "models": {name: {"covariance_type", "n_components",
                                               "n_features", "min_covar"}, ...},
                             "feature_names": [...] or null,
                             "window_s": seconds or null,
                             "metadata": {free-form JSON}}
    <name>/startprob_.npy   (n_components,)
    <name>/transmat_.npy    (n_components, n_components)
    <name>/means_.npy       (n_components, n_features)
    <name>/covars_.npy      compact form of covariance_type (see _emissions)

Loading checks every field with the checks that assigning the parameter
runs, once; errors name the file and the field, e.g.
``model file models/naive.npz: pick_0/transmat_ row 3 sums to 0.0``.
Files are written to a temporary name and renamed, so a reader never sees
half a file.
"""

import json
import math
import os
import pathlib
import struct
import zipfile
import zlib
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Union

import numpy as np

from ._emissions import compact_shape
from .gaussian_hmm import GaussianHMM

if TYPE_CHECKING:
    from .streaming import SlidingWindowScorer

FORMAT = "gaze_intent_nodes.hmm"
FORMAT_VERSION = 1
_FIELDS = ("startprob_", "transmat_", "means_", "covars_")


class ModelFileError(ValueError):
    """A model file that cannot be read or is inconsistent."""

    def __init__(self, path: Union[str, os.PathLike], problem: str):
        self.path = str(path)
        self.problem = problem
        super().__init__(f"model file {path}: {problem}")


@dataclass
class ModelBank:
    """Named, fitted GaussianHMMs (in order) and what they were trained on.

    ``feature_names`` (one per feature) and ``window_s`` (the scoring window,
    seconds) are optional; ``metadata`` is any JSON-serialisable dict.
    """

    models: dict
    feature_names: tuple = None
    window_s: float = None
    metadata: dict = field(default_factory=dict)

    def __post_init__(self):
        if not isinstance(self.models, Mapping) or not self.models:
            raise ValueError("models must be a non-empty mapping of name -> GaussianHMM")
        self.models = dict(self.models)
        n_features = set()
        for name, model in self.models.items():
            if not isinstance(name, str) or not name or "/" in name or name == "metadata.json":
                raise ValueError(f"model name {name!r} must be a non-empty string without '/'")
            if not isinstance(model, GaussianHMM):
                raise ValueError(f"model {name!r} is a {type(model).__name__}, not a GaussianHMM")
            try:
                n_features.add(model._compiled().n_features)
            except ValueError as e:
                raise ValueError(f"model {name!r}: {e}") from None
        if len(n_features) != 1:
            raise ValueError(f"models have different n_features: {sorted(n_features)}")
        self.n_features = n_features.pop()
        if self.feature_names is not None:
            names = self.feature_names
            if isinstance(names, str) or not all(isinstance(n, str) for n in names):
                raise ValueError(f"feature_names must be a sequence of strings, got {names!r}")
            if len(names) != self.n_features:
                raise ValueError(f"feature_names has {len(names)} names but the models "
                                 f"have {self.n_features} features")
            self.feature_names = tuple(names)
        if self.window_s is not None:
            if (not isinstance(self.window_s, (int, float)) or isinstance(self.window_s, bool)
                    or not math.isfinite(self.window_s) or self.window_s <= 0):
                raise ValueError(f"window_s must be a positive number of seconds, got "
                                 f"{self.window_s!r}")
            self.window_s = float(self.window_s)
        if not isinstance(self.metadata, dict):
            raise ValueError(f"metadata must be a dict, got {type(self.metadata).__name__}")
        try:
            json.dumps(self.metadata, allow_nan=False)
        except (TypeError, ValueError) as e:
            raise ValueError(f"metadata is not JSON-serialisable ({e})") from None

    def scorer(self, window: int) -> "SlidingWindowScorer":
        """A :class:`SlidingWindowScorer` with one channel per model, in order."""
        from .streaming import SlidingWindowScorer
        return SlidingWindowScorer(self.models, window)

    def single(self, path: Union[str, os.PathLike] = "<bank>") -> GaussianHMM:
        """The one model of a single-model bank."""
        if len(self.models) != 1:
            raise ModelFileError(path,
                                 f"holds {len(self.models)} models ({', '.join(self.models)}); "
                                 f"use ModelBank.load")
        return next(iter(self.models.values()))

    # -- writing ------------------------------------------------------------

    def save(self, path: Union[str, os.PathLike]) -> None:
        path = pathlib.Path(path)
        meta = {
            "format": FORMAT,
            "format_version": FORMAT_VERSION,
            "models": {name: {"covariance_type": m.covariance_type, "n_components": m.n_components,
                              "n_features": m.n_features, "min_covar": m.min_covar}
                       for name, m in self.models.items()},
            "feature_names": list(self.feature_names) if self.feature_names is not None else None,
            "window_s": self.window_s,
            "metadata": self.metadata,
        }
        tmp = path.with_name(path.name + ".tmp")
        try:
            with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as zf:
                zf.writestr("metadata.json", json.dumps(meta, indent=2, allow_nan=False))
                for name, m in self.models.items():
                    for f in _FIELDS:
                        arr = m._covars_ if f == "covars_" else getattr(m, f)
                        with zf.open(f"{name}/{f}.npy", "w", force_zip64=True) as out:
                            np.lib.format.write_array(out, np.ascontiguousarray(arr),
                                                      allow_pickle=False)
            os.replace(tmp, path)
        finally:
            tmp.unlink(missing_ok=True)

    # -- reading ------------------------------------------------------------

    @classmethod
    def load(cls, path: Union[str, os.PathLike]) -> "ModelBank":
        def fail(problem):
            raise ModelFileError(path, problem) from None

        try:
            with open(path, "rb") as f:
                magic = f.read(6)
        except FileNotFoundError:
            fail("no such file")
        except OSError as e:
            fail(f"cannot be read ({e.strerror or e})")
        if magic == b"\x93NUMPY":
            fail("holds a single array, not a .npz archive of models")
        if not magic.startswith(b"PK\x03\x04") or not zipfile.is_zipfile(path):
            # np.load would take such bytes for a pickle and say so: name what is wrong instead
            fail("not a readable .npz archive (no zip signature or directory: truncated, or not a "
                 "model file)")
        try:
            npz = np.load(path, allow_pickle=False)
        except _CORRUPT as e:
            fail(f"not a readable .npz archive ({e})")
        with npz:
            meta = _read_metadata(npz, fail)
            expected = {"metadata.json"} | {f"{n}/{f}" for n in meta["models"] for f in _FIELDS}
            extra = sorted(set(npz.files) - expected)
            if extra:
                fail(f"unexpected member {extra[0]!r}")
            models = {name: _read_model(npz, name, spec, fail)
                      for name, spec in meta["models"].items()}
        try:
            return cls(models, feature_names=meta.get("feature_names"),
                       window_s=meta.get("window_s"), metadata=meta.get("metadata") or {})
        except ValueError as e:
            fail(str(e))


# What reading a damaged archive or member raises: a bad CRC or zip structure (BadZipFile),
# damaged deflate data (zlib.error), a member cut short (EOFError), a bad .npy header
# (ValueError), a damaged compression-method field (NotImplementedError), ...
_CORRUPT = (OSError, ValueError, EOFError, zipfile.BadZipFile, zlib.error, NotImplementedError,
            RuntimeError, struct.error, KeyError)


def _member(npz, key, fail):
    """Member `key` (without .npy) of the open archive; a damaged one fails naming it."""
    try:
        return npz[key]
    except ValueError as e:
        if "allow_pickle" in str(e) or "pickled" in str(e):
            fail(f"{key} cannot be read without pickle ({e})")
        fail(f"{key} is damaged ({e})")
    except _CORRUPT as e:
        kind = "zlib.error" if isinstance(e, zlib.error) else type(e).__name__
        fail(f"{key} is damaged ({kind}: {e})")


def _read_metadata(npz, fail):
    if "metadata.json" not in npz.files:
        fail("metadata.json is missing")
    raw = _member(npz, "metadata.json", fail)
    try:
        meta = json.loads(raw.decode("utf-8"))
    except (ValueError, AttributeError) as e:
        fail(f"metadata.json is not valid JSON ({e})")
    if not isinstance(meta, dict):
        fail("metadata.json must hold a JSON object")
    if meta.get("format") != FORMAT:
        fail(f"format is {meta.get('format')!r}, expected {FORMAT!r}")
    version = meta.get("format_version")
    if not isinstance(version, int) or isinstance(version,
                                                  bool) or not 1 <= version <= FORMAT_VERSION:
        fail(f"format_version {version!r} is not supported (this reader knows 1 to "
             f"{FORMAT_VERSION})")
    if not isinstance(meta.get("models"), dict) or not meta["models"]:
        fail("models is missing or empty")
    return meta


def _read_model(npz, name, spec, fail):
    where = f"models.{name}"
    if not isinstance(spec, dict):
        fail(f"{where} must be a JSON object")
    for key in ("covariance_type", "n_components", "n_features"):
        if key not in spec:
            fail(f"{where}.{key} is missing")
    nf = spec["n_features"]
    if not isinstance(nf, int) or isinstance(nf, bool) or nf < 1:
        fail(f"{where}.n_features must be a positive integer, got {nf!r}")
    try:
        model = GaussianHMM(n_components=spec["n_components"],
                            covariance_type=spec["covariance_type"],
                            min_covar=spec.get("min_covar", 1e-3))
    except ValueError as e:
        fail(f"{where}: {e}")
    k = model.n_components
    shapes = {"startprob_": (k,), "transmat_": (k, k), "means_": (k, nf),
              "covars_": compact_shape(model.covariance_type, k, nf)}
    for f in _FIELDS:
        key = f"{name}/{f}"
        if key not in npz.files:
            fail(f"{key} is missing")
        arr = _member(npz, key, fail)
        if not isinstance(arr, np.ndarray) or arr.dtype.kind not in "fiu":
            kind = arr.dtype if isinstance(arr, np.ndarray) else "not an array"
            fail(f"{key} has dtype {kind}, expected floating point")
        if arr.shape != shapes[f]:
            fail(f"{key} has shape {arr.shape}, expected {shapes[f]}")
        try:
            setattr(model, "_covars_" if f == "covars_" else f, arr)
        except ValueError as e:
            fail(f"{name}/{e}")
    return model
