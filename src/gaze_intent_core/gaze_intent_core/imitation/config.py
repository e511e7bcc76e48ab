"""The one JSON form of the imitation networks' config dataclasses (saved in their model files).

A config is a frozen dataclass of numbers, strings and tuples of ints; JSON has no tuple,
so `to_dict` writes tuples as lists and `from_dict` turns them back (their numbers keep
JSON's int or float). `from_dict` wants
exactly the dataclass's fields: a missing or an unknown one is a ValueError naming it (the
model file loader reports it under `config`), so a file never runs with a default it did
not say.
"""
from dataclasses import asdict, fields


class JsonConfig:
    """Mixin of a frozen dataclass: to_dict / from_dict for its model file."""

    def to_dict(self) -> dict:
        return {k: list(v) if isinstance(v, tuple) else v for k, v in asdict(self).items()}

    @classmethod
    def from_dict(cls, d: dict) -> "JsonConfig":
        if not isinstance(d, dict):
            raise ValueError("expected a mapping of fields, got %r" % (d,))
        known = {f.name: f for f in fields(cls)}
        unknown, missing = sorted(set(d) - set(known)), sorted(set(known) - set(d))
        if unknown:
            raise ValueError("%s is not a field of %s" % (unknown[0], cls.__name__))
        if missing:
            raise ValueError("%s: missing" % missing[0])
        out = {}
        for k, v in d.items():
            if isinstance(known[k].default, tuple):
                if not isinstance(v, list):
                    raise ValueError("%s: expected a list, got %r" % (k, v))
                out[k] = tuple(v)
            else:
                out[k] = v
        return cls(**out)
