"""Parameter declaration with descriptors and validation (STYLE.md, demo_nodes_py).

`declare_validated(node, specs)` declares each parameter with a description and
refuses a bad value at start-up with an error naming the parameter; later
`ros2 param set`-style changes go through the same checks via an on-set callback
(`SetParametersResult(successful=False, reason=...)`).
"""
from dataclasses import dataclass
from typing import Any, Callable, Optional

from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult


class ParameterError(ValueError):
    """A node parameter has a bad value; the message names the node and parameter."""


@dataclass
class Param:
    name: str
    default: Any
    description: str
    check: Optional[Callable[[Any], Optional[str]]] = None  # returns an error text or None
    read_only: bool = False


def positive(v):
    return None if (isinstance(v, (int, float)) and v > 0) else "must be > 0, got %r" % (v,)


def non_negative(v):
    return None if (isinstance(v, (int, float)) and v >= 0) else "must be >= 0, got %r" % (v,)


def in_range(lo, hi):
    def check(v):
        ok = isinstance(v, (int, float)) and lo <= v <= hi
        return None if ok else "must be in [%g, %g], got %r" % (lo, hi, v)
    return check


def one_of(*choices):
    def check(v):
        return None if v in choices else "must be one of %s, got %r" % (", ".join(map(repr, choices)), v)
    return check


def declare_validated(node, specs):
    """Declare `specs` (list of Param) on `node`; return {name: value}. Raises ParameterError."""
    by_name = {}
    values = {}
    for spec in specs:
        desc = ParameterDescriptor(description=spec.description, read_only=spec.read_only)
        value = node.declare_parameter(spec.name, spec.default, desc).value
        err = spec.check(value) if spec.check else None
        if err:
            raise ParameterError("node %s: parameter '%s' %s" % (node.get_name(), spec.name, err))
        values[spec.name] = value
        by_name[spec.name] = spec

    def on_set(params):
        for p in params:
            spec = by_name.get(p.name)
            if spec is None or spec.check is None:
                continue
            err = spec.check(p.value)
            if err:
                return SetParametersResult(successful=False, reason="parameter '%s' %s" % (p.name, err))
        return SetParametersResult(successful=True)

    node.add_on_set_parameters_callback(on_set)
    return values
