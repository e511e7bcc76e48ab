"""Reading a user's YAML file (scene, operator profile, dataset spec, training config, a
node's parameter file): what can be wrong with the file itself, in one line.

Each loader keeps its own error class and wording for the keys; `read_yaml` raises
`YamlFileError(path, problem)` for the file as a whole (missing, not text, not YAML,
not a mapping), and the loader re-raises it as its own error naming the file.
"""
import os
from typing import Any, Union

import yaml


class YamlFileError(ValueError):
    def __init__(self, path: Union[str, os.PathLike], problem: str):
        self.path, self.problem = str(path), problem
        super().__init__("%s: %s" % (path, problem))


def read_yaml(path: Union[str, os.PathLike], mapping: bool = True) -> Any:
    """The document of the YAML file at `path` (a dict if `mapping`); YamlFileError otherwise."""
    try:
        with open(path, "rb") as f:
            raw = f.read()
    except FileNotFoundError:
        raise YamlFileError(path, "no such file") from None
    except OSError as exc:
        raise YamlFileError(path, "cannot be read (%s)" % (exc.strerror or exc)) from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise YamlFileError(path, "not a text file (byte %d is not UTF-8)" % exc.start) from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = (" at line %d, column %d" % (mark.line + 1, mark.column + 1)
                 if mark is not None else "")
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise YamlFileError(path, "not valid YAML%s: %s" % (where, problem)) from None
    except RecursionError:
        raise YamlFileError(path, "not valid YAML: nested too deeply") from None
    if mapping and not isinstance(data, dict):
        raise YamlFileError(path, "expected a mapping of keys at the top level, got %s"
                            % ("an empty file" if data is None else "a %s" % type(data).__name__))
    return data
