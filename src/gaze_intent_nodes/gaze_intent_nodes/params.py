"""Parameter declaration with descriptors and validation (as ros2/demos' demo_nodes_py declares
them).

`declare_validated(node, specs)` declares each parameter with a description and
refuses a bad value at start-up with one line naming the node and the parameter;
later `ros2 param set`-style changes go through the same checks via an on-set
callback (`SetParametersResult(successful=False, reason=...)`).

What rclpy alone gets wrong, and what is done here instead:

- Types. rclpy types a parameter by its default and refuses an integer for a
  double with a traceback (InvalidParameterTypeException). Here the value given
  is read first and checked against the type of the default: an integer is taken
  for a double (`-p window_s:=1`, `ros2 param set ... 2`), anything else that does
  not fit is one line (`must be a number, got 'abc' (a string)`).
- Overrides of one name from two sources. rcl merges `--params-file` and `-p`
  into one value slot per type and rclpy reads the slots in the order bool,
  integer, double, string: with the node's file giving `kappa: 0.0`,
  `-p kappa:=abc` fills the string slot and rclpy still reads 0.0 (the scripts
  in scripts/ always pass the node's file first, so every mistyped `-p` was
  dropped in silence). The process's `--ros-args` are therefore read again here,
  in order, and the last value given wins, as rcl documents.
- Unknown names. rclpy ignores an override nobody declares; here any override
  for this node (from `-p` or a params file section matching it) that no Param
  declares is refused with the close matches (difflib), except rclpy's own
  parameters (use_sim_time, start_type_description_service, qos_overrides.*).
- Numbers. The range checks (positive, non_negative, in_range, finite) refuse
  NaN and infinities: a rate of .inf busy-loops a timer, a NaN threshold makes
  every comparison false.
"""
import array
import difflib
import math
import re
import sys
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


# rclpy's own parameters, which overrides may always set
BUILTIN_PARAMETERS = ("use_sim_time", "start_type_description_service")
BUILTIN_PREFIXES = ("qos_overrides.",)


def _is_number(v):
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def finite(v):
    return None if (_is_number(v)
                    and math.isfinite(v)) else "must be a finite number, got %r" % (v,)


def positive(v):
    return None if (_is_number(v) and math.isfinite(v)
                    and v > 0) else "must be finite and > 0, got %r" % (v,)


def non_negative(v):
    return None if (_is_number(v) and math.isfinite(v)
                    and v >= 0) else "must be finite and >= 0, got %r" % (v,)


def in_range(lo, hi):
    def check(v):
        ok = _is_number(v) and math.isfinite(v) and lo <= v <= hi
        return None if ok else "must be in [%g, %g], got %r" % (lo, hi, v)
    return check


def one_of(*choices):
    def check(v):
        return None if v in choices else "must be one of %s, got %r" % (", ".join(map(repr,
                                                                                      choices)), v)
    return check


# -- types ------------------------------------------------------------------------------------

_KIND_TEXT = {bool: "true or false", int: "an integer", float: "a number", str: "a string"}
_INT64 = (-2**63, 2**63 - 1)


def _kind(value):
    """(element type, is_list) of a default value: bool, int, float or str."""
    if isinstance(value, (list, tuple)):
        if not value:
            raise ValueError("a Param default must not be an empty list (ROS gives [] no type)")
        return _kind(value[0])[0], True
    for t in (bool, int, float, str):
        if isinstance(value, t):
            return t, False
    raise ValueError("a Param default must be a bool, int, float, str or a list of one of these, "
                     "got %r" % (value,))


def _describe(v):
    if v is None:
        return "nothing (an empty list or no value)"
    if isinstance(v, (list, tuple)):
        return "%r (a list)" % (list(v),)
    for t in (bool, int, float, str):
        if isinstance(v, t):
            return "%r (%s)" % (v, {bool: "a bool", int: "an integer", float: "a double",
                                    str: "a string"}[t])
    return repr(v)


def _coerce_scalar(t, v):
    """`v` as type t (an integer is taken for a float), or None if it does not fit."""
    if t is float and _is_number(v):
        return float(v)
    if t is int and isinstance(v, int) and not isinstance(v, bool) and _INT64[0] <= v <= _INT64[1]:
        return v
    if t is bool and isinstance(v, bool):
        return v
    if t is str and isinstance(v, str):
        return v
    return None


def coerce(default, value, name="name"):
    """(value in the type of `default`, None) or (None, error text); `name` for the hint."""
    t, is_list = _kind(default)
    if is_list:
        items = list(value) if isinstance(value, (list, tuple, array.array)) else None
        out = None if not items else [_coerce_scalar(t, x) for x in items]
        if out is None or any(x is None for x in out):
            return None, "must be a non-empty list of %ss, got %s" % (
                {bool: "bool", int: "integer", float: "number", str: "string"}[t],
                _describe(value))
        return out, None
    out = _coerce_scalar(t, value)
    if out is None:
        hint = ""
        if t is str and value is not None:
            hint = "; quote it on the command line: -p '%s:=\"%s\"'" % (name, value)
        if t is int and isinstance(value, int) and not isinstance(value, bool):
            hint = " (out of the 64-bit range)"
        return None, "must be %s, got %s%s" % (_KIND_TEXT[t], _describe(value), hint)
    return out, None


# -- the command line, read as rcl does -------------------------------------------------------

_TRUE = ("Y", "y", "yes", "Yes", "YES", "true", "True", "TRUE", "on", "On", "ON")
_FALSE = ("N", "n", "no", "No", "NO", "false", "False", "FALSE", "off", "Off", "OFF")
_INT = re.compile(r"\s*[+-]?(0[xX][0-9a-fA-F]+|0[0-7]*|[1-9][0-9]*)")
_FLOAT = re.compile(r"\s*[+-]?(\.?[0-9][0-9.]*([eE][+-]?[0-9]+)?|nan|inf|infinity)", re.IGNORECASE)
_SPECIAL_FLOAT = {".nan", ".NaN", ".NAN", ".inf", ".Inf", ".INF"}


def _rcl_scalar(node):
    """The value rcl's YAML parser (rcl_yaml_param_parser get_value) gives a scalar node:
    a quoted scalar is a string; else bool words, integers (strtol base 0), doubles
    (strtod, .inf/.nan), else a string."""
    text = node.value
    if node.style in ("'", '"'):
        return text
    if text in _TRUE:
        return True
    if text in _FALSE:
        return False
    if _INT.fullmatch(text):
        v = int(text.strip(), 8 if re.fullmatch(r"\s*[+-]?0[0-7]+", text) else 0)
        if _INT64[0] <= v <= _INT64[1]:       # else strtol overflows and rcl reads a double
            return v
    bare = text.lstrip("+-")
    if bare in _SPECIAL_FLOAT:
        return float(("-" if text.startswith("-") else "") + bare[1:])
    if _FLOAT.fullmatch(text):
        try:
            return float(text)
        except ValueError:
            pass
    return text


def _rcl_value(node):
    import yaml
    if isinstance(node, yaml.SequenceNode):
        return [_rcl_scalar(n) for n in node.value if isinstance(n, yaml.ScalarNode)]
    if isinstance(node, yaml.ScalarNode):
        return _rcl_scalar(node)
    return None


def _node_pattern(pattern):
    """A regex for an rcl node-name pattern (/**: any namespace, *: one name)."""
    parts = [p for p in pattern.strip("/").split("/") if p]
    rx = "".join("(/[^/]+)*" if p == "**" else "/[^/]+" if p == "*" else "/" + re.escape(p)
                 for p in parts)
    return re.compile("^%s$" % rx)


def _matches(pattern, node_name, fqn):
    if pattern == node_name:
        return True
    return bool(_node_pattern(pattern if pattern.startswith("/") else "/" + pattern).match(fqn))


def _file_values(path, node_name, fqn):
    """{name: value} of the sections of a params file that apply to this node, in file order."""
    import yaml
    try:
        with open(path, encoding="utf-8") as f:
            root = yaml.compose(f)
    except (OSError, UnicodeDecodeError, yaml.YAMLError):
        return {}      # rcl has refused this file already; nothing of it reached the node
    out = {}

    def params(node, prefix):
        for k, v in node.value:
            name = prefix + str(k.value)
            if isinstance(v, yaml.MappingNode):
                params(v, name + ".")
            else:
                out[name] = _rcl_value(v)

    def walk(node, path_keys):
        if not isinstance(node, yaml.MappingNode):
            return
        for k, v in node.value:
            key = str(k.value)
            if key == "ros__parameters":
                if isinstance(v, yaml.MappingNode) and _matches("/".join(path_keys), node_name,
                                                                fqn):
                    params(v, "")
            else:
                walk(v, path_keys + [key])

    walk(root, [])
    return out


def command_line_values(node, argv=None, origins=None):
    """{name: value} for `node` from the `--ros-args` of argv (default sys.argv, what rclpy.init
    reads when given no args), the last `-p` or `--params-file` giving a name winning; `origins`
    (a dict) gets the params file each name came from ("-p" for the command line)."""
    import yaml
    argv = sys.argv if argv is None else argv
    name, fqn = node.get_name(), node.get_fully_qualified_name()
    out = {}
    in_ros, i = False, 0
    while i < len(argv):
        a = argv[i]
        if a == "--ros-args":
            in_ros = True
        elif a == "--" and in_ros:
            in_ros = False
        elif in_ros and a in ("-p", "--param") and i + 1 < len(argv):
            i += 1
            lhs, sep, text = argv[i].partition(":=")
            if sep:
                target, _, pname = lhs.rpartition(":")
                if not target or _matches(target, name, fqn):
                    try:
                        out[pname] = _rcl_value(yaml.compose(text)) if text.strip() else ""
                    except yaml.YAMLError:
                        continue   # rcl refuses it at init
                    if origins is not None:
                        origins[pname] = "-p"
        elif in_ros and a == "--params-file" and i + 1 < len(argv):
            i += 1
            values = _file_values(argv[i], name, fqn)
            out.update(values)
            if origins is not None:
                origins.update(dict.fromkeys(values, argv[i]))
        i += 1
    return out


def _same_type(a, b):
    if isinstance(a, (list, array.array)) and isinstance(b, (list, array.array)):
        return not a or not b or type(a[0]) is type(b[0])
    return type(a) is type(b)


def overrides(node, argv=None, origins=None):
    """{name: value} of every override given to `node`: rclpy's (parameter_overrides and the
    --ros-args), corrected by command_line_values where rcl's merge kept an earlier value of
    another type; `origins` as for command_line_values."""
    # rclpy keeps the overrides in Node._parameter_overrides (no public accessor; stable
    # Humble-Jazzy)
    given = {k: p.value for k, p in node._parameter_overrides.items()}
    for k, v in command_line_values(node, argv, origins).items():
        if k not in given or not _same_type(given[k], v):
            given[k] = v
    return given


def _builtin(name):
    return name in BUILTIN_PARAMETERS or name.startswith(BUILTIN_PREFIXES)


# -- declaration --------------------------------------------------------------------------------

def declare_validated(node, specs, argv=None, last=True):
    """Declare `specs` (list of Param) on `node`; return {name: value}. Raises ParameterError.
    `argv`: the command line rclpy was initialised with (default sys.argv). `last`: this is the
    node's last declaration, so an override that no parameter declared so far takes is refused;
    a node whose further parameters depend on a first one (intent_estimator's model_kind)
    declares that first set with last=False and the rest with last=True."""
    by_name = {}
    values = {}
    origins = {}
    given = overrides(node, argv, origins)

    def fail(name, err):
        where = origins.get(name, "-p")
        raise ParameterError("node %s: parameter '%s' %s%s" % (node.get_name(), name, err,
                                                               "" if where == "-p"
                                                               else " (in %s)" % where))

    for spec in specs:
        value = given.get(spec.name, spec.default)
        value, err = coerce(spec.default, value, spec.name)
        # the checks are for values given; a default may stand for "not given" (kappa: NaN = the
        # model file's own), which a user cannot then pass by hand
        if err is None and spec.check is not None and spec.name in given:
            err = spec.check(value)
        if err:
            fail(spec.name, err)
        desc = ParameterDescriptor(description=spec.description, read_only=spec.read_only)
        values[spec.name] = node.declare_parameter(spec.name, value, desc,
                                                   ignore_override=True).value
        by_name[spec.name] = spec

    for k in BUILTIN_PARAMETERS:
        # rclpy declared these before us, from rcl's merge: refuse what it took in silence
        if k in given and node.has_parameter(k):
            _, err = coerce(node.get_parameter(k).value, given[k], k)
            if err:
                fail(k, err)
    unknown = sorted(k for k in given if not node.has_parameter(k) and not _builtin(k))
    if unknown and last:
        # the hint names every parameter declared so far, of this call and of earlier ones
        declared = sorted(n for n in node.list_parameters([], 0).names if not _builtin(n))
        close = difflib.get_close_matches(unknown[0], declared, n=3)
        fail(unknown[0], "is not a parameter of this node%s" % (
            " (did you mean %s?)" % " or ".join("'%s'" % c for c in close) if close
            else "; its parameters: " + ", ".join(declared)))

    def pre_set(params):
        # `ros2 param set NODE window_s 2` sends an integer: take it for the double, as at start-up
        from rclpy.parameter import Parameter
        out = []
        for p in params:
            spec = by_name.get(p.name)
            if spec is not None:
                v, err = coerce(spec.default, p.value)
                if err is None and not _same_type(v, p.value):
                    p = Parameter(p.name, value=v)
            out.append(p)
        return out

    def on_set(params):
        for p in params:
            spec = by_name.get(p.name)
            if spec is None:
                continue
            v, err = coerce(spec.default, p.value)
            if err is None and spec.check is not None:
                err = spec.check(v)
            if err:
                return SetParametersResult(successful=False,
                                           reason="parameter '%s' %s" % (p.name, err))
        return SetParametersResult(successful=True)

    node.add_pre_set_parameters_callback(pre_set)
    node.add_on_set_parameters_callback(on_set)
    return values
