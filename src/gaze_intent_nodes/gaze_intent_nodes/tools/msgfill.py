"""Fill any ROS 2 message with distinct non-default values (for round-trip checks).

Used by the interface probe and the tests: a field left at its default would
pass a round trip even if the definitions on both sides disagreed about it.
"""
import importlib
import re

_PRIMS = {
    "boolean": lambda i: True,
    "octet": lambda i: bytes([(7 + i) % 256]),
    "char": lambda i: (7 + i) % 128,
    "float": lambda i: 1.25 + i,
    "double": lambda i: -2.5 + 0.125 * i,
    "int8": lambda i: -3 - (i % 50), "uint8": lambda i: 3 + (i % 200),
    "int16": lambda i: -300 - i, "uint16": lambda i: 300 + i,
    "int32": lambda i: -70000 - i, "uint32": lambda i: 70000 + i,
    "int64": lambda i: -(2 ** 40) - i, "uint64": lambda i: 2 ** 40 + i,
    "string": lambda i: "s%d_é" % i, "wstring": lambda i: "w%d" % i,
}


def _msg_class(type_str):
    pkg, name = type_str.split("/")
    return getattr(importlib.import_module(pkg + ".msg"), name)


def _value(type_str, i):
    m = re.fullmatch(r"sequence<(.+?)(, \d+)?>", type_str)
    if m:
        return [_value(m.group(1), i + k) for k in range(2)]
    m = re.fullmatch(r"(.+)\[(\d+)\]", type_str)
    if m:
        return [_value(m.group(1), i + k) for k in range(int(m.group(2)))]
    base = re.sub(r"<\d+>$", "", type_str)
    if base in _PRIMS:
        return _PRIMS[base](i)
    return filled(_msg_class(base)(), i)


def filled(msg, seed=0):
    """Set every field of `msg` to a non-default value derived from `seed`; returns msg."""
    for k, (name, type_str) in enumerate(msg.get_fields_and_field_types().items()):
        value = _value(type_str, seed + 11 * k)
        if name == "w" and type_str == "double":  # quaternions keep valid-looking values
            value = 0.5
        setattr(msg, name, value)
    return msg


def to_plain(obj):
    """`rclpy` message or rosbags dataclass -> nested plain Python (lists, floats, strs)."""
    import numpy as np

    if hasattr(obj, "get_fields_and_field_types"):
        return {n: to_plain(getattr(obj, n)) for n in obj.get_fields_and_field_types()}
    if hasattr(obj, "__dataclass_fields__"):
        # rosbags dataclasses list constants (upper case) among their fields
        return {n: to_plain(getattr(obj, n)) for n in obj.__dataclass_fields__
                if n != "__msgtype__" and not n.isupper()}
    if isinstance(obj, (list, tuple)) or (hasattr(obj, "tolist") and not np.isscalar(obj)):
        return [to_plain(x) for x in (obj.tolist() if hasattr(obj, "tolist") else obj)]
    if isinstance(obj, (bytes, bytearray)):
        return list(obj)
    if isinstance(obj, np.generic):
        return obj.item()
    return obj
