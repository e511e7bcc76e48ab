"""The learned models' files: .npz archives of arrays with a JSON member, no pickle.

One way to write them (`write_npz`: to a temporary name, then renamed, so a
reader never sees half a file) and the checks every reader makes first
(`open_npz`, `json_member`, `check_format`), each problem reported through the
caller's `fail(field, problem)`, which raises the error naming the file.
"""
import json
import os
from typing import Any, Callable, Mapping, Sequence

import numpy as np

Fail = Callable[[str, str], None]


def write_npz(path: str, arrays: Mapping[str, np.ndarray]) -> None:
    """Write `arrays` as an uncompressed .npz at `path` (its folder made if missing)."""
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    tmp = path + ".tmp.npz"
    np.savez(tmp, **arrays)
    os.replace(tmp, path)


def open_npz(path: str, what: str, fail: Fail) -> Any:
    """The open archive (a context manager) at `path`; FileNotFoundError "<what> <path> does not
    exist", fail("file", ...) when it is no npz archive."""
    if not os.path.exists(path):
        raise FileNotFoundError("%s %s does not exist" % (what, path))
    try:
        return np.load(path, allow_pickle=False)
    except (OSError, ValueError) as exc:
        fail("file", "not an npz archive (%s)" % exc)


def json_member(npz: Any, key: str, fail: Fail) -> Any:
    """The JSON object stored as a string array under `key`."""
    if key not in npz.files:
        fail(key, "missing")
    try:
        return json.loads(str(npz[key]))
    except ValueError as exc:
        fail(key, "not JSON (%s)" % exc)


def check_format(meta: Any, fmt: str, version: int, fail: Fail,
                 features: Sequence[str] = ()) -> None:
    """`meta` is an object of format `fmt`, `version` (and, given, of these feature names)."""
    if not isinstance(meta, dict) or meta.get("format") != fmt:
        fail("format", "%r, expected %r" % (meta.get("format") if isinstance(meta, dict) else meta,
                                            fmt))
    if meta.get("format_version") != version:
        fail("format_version", "%r, expected %d" % (meta.get("format_version"), version))
    if features and meta.get("features") != list(features):
        fail("features", "%r, expected %r" % (meta.get("features"), list(features)))
