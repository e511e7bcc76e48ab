"""The one way the converters build a message: `constructor(cls)(field=value, ...)`.

A generated message constructor builds a default sub-message for every sub-message field
even when one is given, and imports inside __init__; at 100 Hz over a dozen topics that is
most of the generator's message cost. `constructor(cls)` returns a function that takes
every field of `cls` by name (all required, nothing defaulted) and stores each value the
way the generated setter stores it with field checks off (the default): a number
sequence as array.array of the field's type code, a fixed-size number array as a numpy
array of its dtype, everything else as given. An array.array or numpy array that already
has the right type is kept, not copied: the caller hands it over and never modifies it
(so an unchanged mesh is the very same array in consecutive scenes, which the eye
tracker need not compare). The messages equal the generated constructors' and serialize
to the same bytes (tests/test_convert.py). Field checks are not run, also under
ROS_PYTHON_CHECK_FIELDS=1; the converters give the types the fields declare.
"""
import array

import numpy as np
from rosidl_parser.definition import AbstractSequence, Array, BasicType

# rosidl basic type -> array.array type code (the generated setters' choice)
_CODES = {"float": "f", "double": "d", "int8": "b", "uint8": "B", "int16": "h", "uint16": "H",
          "int32": "i", "uint32": "I", "int64": "q", "uint64": "Q"}
_DTYPES = {"float": np.float32, "double": np.float64, "int8": np.int8, "uint8": np.uint8,
           "int16": np.int16, "uint16": np.uint16, "int32": np.int32, "uint32": np.uint32,
           "int64": np.int64, "uint64": np.uint64}
_BUILT = {}


def _store(slot_type):
    """The expression template that stores `v` as the generated setter does (checks off)."""
    value_type = getattr(slot_type, "value_type", None)
    if isinstance(value_type, BasicType) and value_type.typename in _CODES:
        if isinstance(slot_type, AbstractSequence):
            return "_seq(%%s, %r)" % _CODES[value_type.typename]
        if isinstance(slot_type, Array):
            return "_arr(%%s, _DT[%r])" % value_type.typename
    return "%s"


def _seq(v, code):
    return v if type(v) is array.array and v.typecode == code else array.array(code, v)


def _arr(v, dtype):
    return v if type(v) is np.ndarray and v.dtype == dtype else np.array(v, dtype=dtype)


def constructor(cls):
    """A function building a `cls` from all its fields by keyword (module docstring)."""
    f = _BUILT.get(cls)
    if f is not None:
        return f
    fields = list(cls.get_fields_and_field_types())
    slots = list(cls.__slots__)
    missing = [n for n in fields if "_" + n not in slots]
    if missing:
        raise TypeError("%s: no slot for field(s) %s; the converters need rosidl's generated slots"
                        % (cls.__name__, ", ".join(missing)))
    types = dict(zip((s[1:] for s in slots if s != "_check_fields"), cls.SLOT_TYPES))
    lines = ["def build(*, %s):" % ", ".join(fields) if fields else "def build():",
             "    m = _new(_cls)", "    m._check_fields = False"]
    lines += ["    m._%s = %s" % (n, _store(types[n]) % n) for n in fields]
    lines.append("    return m")
    ns = {"_new": object.__new__, "_cls": cls, "_seq": _seq, "_arr": _arr, "_DT": _DTYPES}
    exec(compile("\n".join(lines), "<constructor %s>" % cls.__name__, "exec"), ns)
    f = ns["build"]
    f.__doc__ = "%s from all its fields (messages.build.constructor)." % cls.__name__
    _BUILT[cls] = f
    return f
