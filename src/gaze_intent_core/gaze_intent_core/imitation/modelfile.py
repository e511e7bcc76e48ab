"""Model files of the imitation networks: the weights as .npy members of a zip (.npz) and a
JSON member, no pickle (as hmm/io.py).

    metadata.json    {"format": "gaze_intent_nodes.imitation", "format_version": 1,
                      "kind": "mdn" | "regression" | ..., "config": {...}, "metadata": {...}}
    <param>.npy      float32, one per entry of the network's state_dict

Loading builds the network of `kind` from `config` and requires exactly its parameters
with their shapes, all finite; every problem is a ModelFileError naming the file and
the field. Files are written to a temporary name and renamed.
"""
import io
import json
import os
import zipfile
from typing import Optional, Tuple

import numpy as np
import torch

FORMAT = "gaze_intent_nodes.imitation"
FORMAT_VERSION = 1


class ModelFileError(ValueError):
    def __init__(self, path: str, problem: str):
        self.path, self.problem = str(path), problem
        super().__init__("model file %s: %s" % (path, problem))


def _builders():
    from .mdn import GazeMDN, GazeRegressor, NetConfig
    out = {"mdn": (GazeMDN, NetConfig), "regression": (GazeRegressor, NetConfig)}
    try:
        from .policy import POLICY_KINDS
        out.update(POLICY_KINDS)
    except ImportError:       # the policies are optional for the gaze models
        pass
    return out


def save(path: str, net: torch.nn.Module, metadata: Optional[dict] = None) -> None:
    """Write `net` (a network of this package: .kind, .cfg) with JSON-serialisable metadata."""
    meta = {"format": FORMAT, "format_version": FORMAT_VERSION, "kind": net.kind,
            "config": net.cfg.to_dict(), "metadata": metadata or {}}
    tmp = str(path) + ".tmp"
    with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as zf:
        zf.writestr("metadata.json", json.dumps(meta, indent=1, sort_keys=True))
        for name, t in net.state_dict().items():
            buf = io.BytesIO()
            a = t.detach().cpu().numpy().astype(np.float32)
            np.lib.format.write_array(buf, a, allow_pickle=False)
            zf.writestr(name + ".npy", buf.getvalue())
    os.replace(tmp, path)


def load(path: str, kind: Optional[str] = None) -> Tuple[torch.nn.Module, dict]:
    """(network in eval mode, metadata dict) of a model file; `kind` = the kind required."""
    def fail(problem):
        raise ModelFileError(path, problem)

    try:
        zf = zipfile.ZipFile(path)
    except (OSError, zipfile.BadZipFile) as exc:
        fail("cannot be read as an npz archive (%s)" % exc)
    with zf:
        try:
            meta = json.loads(zf.read("metadata.json"))
        except KeyError:
            fail("no metadata.json member")
        except ValueError as exc:
            fail("metadata.json is not JSON (%s)" % exc)
        if not isinstance(meta, dict) or meta.get("format") != FORMAT:
            got = meta.get("format") if isinstance(meta, dict) else meta
            fail("format: expected %r, got %r" % (FORMAT, got))
        if meta.get("format_version") != FORMAT_VERSION:
            fail("format_version: expected %d, got %r"
                 % (FORMAT_VERSION, meta.get("format_version")))
        builders = _builders()
        k = meta.get("kind")
        if k not in builders:
            fail("kind: %r is not one of %s" % (k, ", ".join(sorted(builders))))
        if kind is not None and k != kind:
            fail("kind: expected %r, got %r" % (kind, k))
        net_cls, cfg_cls = builders[k]
        try:
            cfg = cfg_cls.from_dict(meta.get("config"))
            net = net_cls(cfg)
        except (TypeError, ValueError, KeyError, RuntimeError) as exc:
            fail("config: %s" % exc)
        state = {}
        names = {n[:-4] for n in zf.namelist() if n.endswith(".npy")}
        want = net.state_dict()
        for name, t in want.items():
            if name not in names:
                fail("%s: missing" % name)
            with zf.open(name + ".npy") as f:
                try:
                    a = np.lib.format.read_array(f, allow_pickle=False)
                except ValueError as exc:
                    fail("%s: %s" % (name, exc))
            if a.shape != tuple(t.shape):
                fail("%s: shape %s, the config needs %s" % (name, a.shape, tuple(t.shape)))
            if not np.isfinite(a).all():
                fail("%s: not finite" % name)
            state[name] = torch.as_tensor(a.astype(np.float32))
        extra = sorted(names - set(want))
        if extra:
            fail("%s: not a parameter of a %s network" % (extra[0], k))
    net.load_state_dict(state)
    net.eval()
    return net, meta.get("metadata", {})
