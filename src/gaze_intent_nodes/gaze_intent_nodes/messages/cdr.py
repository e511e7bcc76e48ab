"""CDR serialisation of the bag schema's messages in Python: the world's and the generator's
one way to serialise.

`Serializer().serialize(msg)` gives the bytes `rclpy.serialization.serialize_message`
gives (little-endian plain CDR, the rosbag2 `cdr` format: encapsulation header, then
every primitive aligned to its size, at most 8, counted from after the header), with
zeros in the alignment padding (rclpy leaves whatever was in memory there). An
encoder per message type is generated from the field definitions of the bag schema's
typestore (bag.schema.typestore, the same .msg files): runs of fixed-size fields are
packed by one precompiled struct per start offset modulo 8, sequences of numbers
are copied as blocks.

Why: rclpy's serialize_message costs 20-130 us per message in the generator's loop;
this costs 2-15 us, and a SceneObject that is the same object as in the previous
scene (world.messages.SceneMsgBuilder reuses unchanged ones, which are never
modified) keeps its bytes. A message of a type outside the schema, or a value its
field's type cannot hold, is refused with a SerializeError naming the type;
tests/test_datagen_fast.py holds the bytes equal to serialize_message on every
message type and on every topic of a generated session.
"""
import array
import struct

from rosbags.interfaces import Nodetype

from ..bag.schema import typestore

HEADER = b"\x00\x01\x00\x00"          # CDR_LE encapsulation, options 0
_PRIM = {  # type: (struct code, size)
    "bool": ("?", 1), "byte": ("B", 1), "char": ("B", 1), "int8": ("b", 1), "uint8": ("B", 1),
    "int16": ("h", 2), "uint16": ("H", 2), "int32": ("i", 4), "uint32": ("I", 4),
    "int64": ("q", 8),
    "uint64": ("Q", 8), "float32": ("f", 4), "float64": ("d", 8),
}
_PADS = [b"\0" * k for k in range(8)]
_U32 = struct.Struct("<I")


class _Run:
    """Consecutive fixed-size primitives: a struct per start offset mod 8 (with its padding)."""

    def __init__(self, items):
        self.items = items            # [(getter expression, struct code, size)]
        self.structs, self.ends = [], []
        for r in range(8):
            off, fmt = r, "<"
            for _, code, size in items:
                pad = -off % min(size, 8)
                fmt += "x" * pad + code
                off += pad + size
            self.structs.append(struct.Struct(fmt))
            self.ends.append(off % 8)


class _Gen:
    def __init__(self, store, cache_types):
        self.store = store
        self.cache_types = cache_types
        self.funcs = {}               # typename -> encoder(buf, msg)
        # typenames whose encoder (transitively) caches nested messages
        self.uses_cache = set()
        self.env = {"_PADS": _PADS, "_U32": _U32, "_seq_block": _seq_block, "_tolist": _tolist}
        self.n = 0

    def func(self, typename):
        f = self.funcs.get(typename)
        if f is None:
            f = self._make(typename)
        return f

    def _flatten(self, typename, expr, out):
        """Field items of a message type: ('let', var, expr) binds a nested message or a fixed
        array to a local, ('prim', expr, code, size) / ('str', expr) / ('strseq', expr) /
        ('seq', expr, code, size) / ('msgseq', expr, typename)."""
        for name, desc in self.store.fielddefs[typename][1]:
            e = "%s.%s" % (expr, name)
            kind = desc[0]
            if kind == Nodetype.NAME:
                var = self._var()
                out.append(("let", var, e))
                self._flatten(desc[1], var, out)
            elif kind == Nodetype.BASE:
                t = desc[1][0]
                if t == "string":
                    out.append(("str", e))
                else:
                    code, size = _PRIM[t]
                    out.append(("prim", e, code, size))
            elif kind == Nodetype.ARRAY:
                (sub, length) = desc[1]
                var = self._var()
                if sub[0] == Nodetype.BASE and sub[1][0] != "string":
                    out.append(("let", var, "_tolist(%s)" % e))
                    code, size = _PRIM[sub[1][0]]
                    for i in range(length):
                        out.append(("prim", "%s[%d]" % (var, i), code, size))
                else:
                    out.append(("let", var, e))
                    for i in range(length):
                        if sub[0] == Nodetype.BASE:
                            out.append(("str", "%s[%d]" % (var, i)))
                        else:
                            self._flatten(sub[1], "%s[%d]" % (var, i), out)
            else:                      # SEQUENCE
                sub = desc[1][0]
                if sub[0] == Nodetype.BASE and sub[1][0] == "string":
                    out.append(("strseq", e))
                elif sub[0] == Nodetype.BASE:
                    code, size = _PRIM[sub[1][0]]
                    out.append(("seq", e, code, size))
                else:
                    out.append(("msgseq", e, sub[1]))
        return out

    def _var(self):
        self.n += 1
        return "_a%d" % self.n

    def _make(self, typename):
        self.funcs[typename] = None   # recursion guard (a type cannot contain itself in ROS 2)
        items = self._flatten(typename, "m", [])
        lines, k = ["def enc(buf, m):"], 0
        i = 0
        while i < len(items):
            it = items[i]
            if it[0] == "let":
                lines.append("    %s = %s" % (it[1], it[2]))
                i += 1
                continue
            if it[0] == "prim":
                j = i
                while j < len(items) and items[j][0] in ("prim", "let"):
                    if items[j][0] == "let":   # bindings have no side effects: before the pack
                        lines.append("    %s = %s" % (items[j][1], items[j][2]))
                    j += 1
                run = _Run([(x[1], x[2], x[3]) for x in items[i:j] if x[0] == "prim"])
                name = "_run%d" % self.n
                self.n += 1
                self.env[name] = run.structs
                vals = ", ".join(x[0] for x in run.items)
                lines.append("    buf += %s[(len(buf) - 4) & 7].pack(%s)" % (name, vals))
                i = j
                continue
            if it[0] == "str":
                lines.append("    s%d = %s.encode()" % (k, it[1]))
                lines.append("    buf += _PADS[-(len(buf) - 4) & 3] + _U32.pack(len(s%d) + 1) + "
                             "s%d + b'\\0'" % (k, k))
                k += 1
            elif it[0] == "strseq":
                # a sequence of strings starts 4-aligned and keeps 4-alignment inside: its bytes do
                # not depend on where it starts (AoI names: the same every sample)
                lines.append("    buf += _PADS[-(len(buf) - 4) & 3] + _strseq(%s)" % it[1])
                self.env["_strseq"] = _strseq
            elif it[0] == "seq":
                _, e, code, size = it
                lines.append("    _seq_block(buf, %s, %r, %d)" % (e, code, size))
            else:                      # msgseq
                _, e, sub = it
                fname = "_enc_%s" % sub.replace("/", "_")
                self.env[fname] = self.func(sub)
                if sub in self.cache_types or sub in self.uses_cache:
                    self.uses_cache.add(typename)
                lines.append("    v%d = %s" % (k, e))
                lines.append("    buf += _PADS[-(len(buf) - 4) & 3] + _U32.pack(len(v%d))" % k)
                if sub in self.cache_types:
                    lines.append("    for x in v%d:" % k)
                    lines.append("        _cached(buf, x, %s)" % fname)
                    self.env["_cached"] = self._cached
                else:
                    lines.append("    for x in v%d:" % k)
                    lines.append("        %s(buf, x)" % fname)
                k += 1
            i += 1
        if len(lines) == 1:
            lines.append("    pass")
        ns = dict(self.env)
        exec(compile("\n".join(lines), "<cdr %s>" % typename, "exec"), ns)
        self.funcs[typename] = ns["enc"]
        return ns["enc"]

    # bytes of reused nested messages: {id: (msg, {start offset mod 8: bytes})}; the
    # reference keeps the id unique; entries of messages no longer sent are dropped
    def _cached(self, buf, x, enc):
        r = (len(buf) - 4) & 7
        e = self._now.get(id(x))
        if e is None:
            e = self._last.get(id(x))
            if e is None or e[0] is not x:
                e = (x, {})
            self._now[id(x)] = e
        b = e[1].get(r)
        if b is None:
            start = len(buf)
            enc(buf, x)
            if r == ((start - 4) & 7):
                e[1][r] = bytes(buf[start:])
        else:
            buf += b


def _seq_block(buf, v, code, size):
    """A sequence of numbers: length, alignment (before the first element only), the elements."""
    n = len(v)
    buf += _PADS[-(len(buf) - 4) & 3] + _U32.pack(n)
    if not n:
        return
    buf += _PADS[-(len(buf) - 4) & (min(size, 8) - 1)]
    if isinstance(v, array.array) and v.typecode == code and v.itemsize == size:
        buf += v.tobytes()
    elif isinstance(v, (bytes, bytearray)) and size == 1:
        buf += v
    elif hasattr(v, "dtype"):
        buf += struct.pack("<%d%s" % (n, code), *v.tolist())
    else:
        _seq_pack(buf, v, code, n)


def _seq_pack(buf, v, code, n):
    buf += struct.pack("<%d%s" % (n, code), *v)


_STRSEQ = {}


def _strseq(v):
    key = tuple(v)
    b = _STRSEQ.get(key)
    if b is None:
        parts = [_U32.pack(len(key))]
        off = 4
        for s in key:
            e = s.encode()
            pad = -off & 3
            parts.append(_PADS[pad] + _U32.pack(len(e) + 1) + e + b"\0")
            off += pad + 4 + len(e) + 1
        b = b"".join(parts)
        if len(_STRSEQ) > 256:
            _STRSEQ.clear()
        _STRSEQ[key] = b
    return b


def _tolist(v):
    return v.tolist() if hasattr(v, "tolist") else list(v)


class Serializer:
    """Fast serialize_message for the types of the bag schema (module docstring)."""

    def __init__(self, cache_types=("gaze_intent_msgs/msg/SceneObject",)):
        self._gen = _Gen(typestore(), set(cache_types))
        self._gen._now, self._gen._last = {}, {}
        self._by_class = {}
        self._caching = set()         # classes whose messages hold cached nested messages

    def encoder(self, cls):
        """The encoder of a message class, or None (not a type of the bag schema)."""
        if cls not in self._by_class:
            enc = None
            try:
                mod = cls.__module__.split(".")     # e.g. gaze_intent_msgs.msg._scene_object
                typename = "%s/msg/%s" % (mod[0], cls.__name__)
                if typename in self._gen.store.fielddefs:
                    enc = self._gen.func(typename)
                    if typename in self._gen.uses_cache:
                        self._caching.add(cls)
            except Exception:                       # not a generated message class
                enc = None
            self._by_class[cls] = enc
        return self._by_class[cls]

    def serialize(self, msg) -> bytes:
        """The CDR bytes of `msg` (module docstring); SerializeError if it cannot be encoded."""
        cls = type(msg)
        enc = self._by_class.get(cls, _UNKNOWN)
        if enc is _UNKNOWN:
            enc = self.encoder(cls)
        if enc is None:
            raise SerializeError("cdr: %s.%s is not a message type of the bag schema"
                                 % (cls.__module__, cls.__name__))
        g = self._gen
        rotate = cls in self._caching
        if rotate:
            g._last, g._now = g._now, {}
        buf = bytearray(HEADER)
        try:
            enc(buf, msg)
        except (struct.error, AttributeError, TypeError, ValueError, OverflowError) as exc:
            if rotate:
                g._now = {}
            raise SerializeError("cdr: %s: a field's value does not fit its type (%s)"
                                 % (cls.__name__, exc)) \
                from None
        return bytes(buf)


class SerializeError(ValueError):
    """A message the serializer cannot encode."""


_UNKNOWN = object()
