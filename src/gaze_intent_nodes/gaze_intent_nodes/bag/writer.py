"""Bag writing shared by the live recorder and the fast generator (one bag schema).

`BagWriter` wraps a `rosbags` rosbag2 writer (MCAP by default, sqlite3 as an
option) and takes already-serialized CDR messages, so the recorder never decodes
what it receives. It never overwrites: a path that exists is refused.

Crash safety (tests/test_bag_tools.py kills a recorder and reads the bag): the rosbags MCAP
writer keeps the open chunk (up to 1 MiB) in memory and writes metadata.yaml only
on close; its sqlite3 writer commits only on close. `flush()` therefore closes
the pending MCAP chunk and flushes/fsyncs the file (or commits sqlite3), so a
SIGKILL loses at most what arrived since the last flush; `bag.recover` makes the
rest readable again. For that, what metadata.yaml would hold is in the MCAP file
as it becomes known: each connection's offered QoS in its Channel record (rosbags
writes it there), and the custom_data in a Metadata record named CUSTOM_DATA_RECORD
written by `set_metadata` (readers skip it; the last one holds every key).
"""
import datetime
import os
import struct

from rosbags.rosbag2 import StoragePlugin, Writer

from .schema import TOPIC_BY_NAME, rosbags_qos, typestore

STORAGES = {"mcap": StoragePlugin.MCAP, "sqlite3": StoragePlugin.SQLITE3}


# MCAP Message record: opcode, length, channel, sequence, times
_MSG_RECORD = struct.Struct("<BQHIQQ")
OP_METADATA = 0x0C
CUSTOM_DATA_RECORD = "gaze_intent_nodes/custom_data"


def _mcap_string(s):
    b = s.encode("utf-8")
    return struct.pack("<I", len(b)) + b


def metadata_record(name, values):
    """An MCAP Metadata record (opcode, length, name, map<string, string>)."""
    body = b"".join(_mcap_string(k) + _mcap_string(v) for k, v in values.items())
    rec = _mcap_string(name) + struct.pack("<I", len(body)) + body
    return struct.pack("<BQ", OP_METADATA, len(rec)) + rec


def _can_inline(writer):
    """Whether BagWriter._write_mcap may stand in for writer.write (rosbags' uncompressed MCAP
    writer with the attributes it uses); otherwise rosbags writes every message itself."""
    try:
        from rosbags.rosbag2.storage_mcap import McapWriter, PendingChunk
        from rosbags.rosbag2.writer import CompressionMode
    except ImportError:
        return False
    st = writer.storage
    return (type(st) is McapWriter and writer.compression_mode == CompressionMode.NONE
            and isinstance(getattr(st, "chunk", None), PendingChunk)
            and all(hasattr(st, a)
                    for a in ("message_start_time", "message_end_time", "channel_stats",
                              "close_chunk"))
            and isinstance(getattr(writer, "counts", None), dict)
            and all(isinstance(getattr(writer, a, None), int)
                    for a in ("min_timestamp", "max_timestamp")))


class BagExistsError(FileExistsError):
    pass


def timestamped_path(directory, prefix="session"):
    """bags/<prefix>_YYYYmmdd_HHMMSS[_N]: a new name, never an existing one."""
    stem = "%s_%s" % (prefix, datetime.datetime.now().strftime("%Y%m%d_%H%M%S"))
    path = os.path.join(directory, stem)
    n = 1
    while os.path.exists(path):
        n += 1
        path = os.path.join(directory, "%s_%d" % (stem, n))
    return path


class BagWriter:
    def __init__(self, path, storage="mcap", inline=True):
        """`inline=False`: every message through rosbags' Writer.write (see _write_mcap)."""
        if storage not in STORAGES:
            raise ValueError("bag storage %r unknown (mcap or sqlite3)" % storage)
        if os.path.exists(path):
            raise BagExistsError("bag %s exists already; a bag is never overwritten" % path)
        parent = os.path.dirname(os.path.abspath(path))
        os.makedirs(parent, exist_ok=True)
        self.path = path
        self.storage = storage
        self._writer = Writer(path, version=9, storage_plugin=STORAGES[storage])
        self._writer.open()
        self._conns = {}
        self.counts = {}
        self._store = typestore()
        self._inline = bool(inline) and _can_inline(self._writer)

    def add_topic(self, topic, msgtype=None, qos=None):
        """Register a topic (type and QoS default to the bag schema's)."""
        if topic in self._conns:
            return self._conns[topic]
        spec = TOPIC_BY_NAME.get(topic)
        if msgtype is None:
            if spec is None:
                raise ValueError("topic %s is not in the bag schema; give its type" % topic)
            msgtype = spec.msgtype
        if qos is None:
            qos = [rosbags_qos(spec.qos if spec else "stream")]
        conn = self._writer.add_connection(topic, msgtype, typestore=self._store,
                                           offered_qos_profiles=qos)
        self._conns[topic] = conn
        self.counts[topic] = 0
        return conn

    def set_metadata(self, key, value):
        """A key/value in the bag's metadata.yaml custom_data (e.g. participant, scene); in an MCAP
        bag also at once in the file (a Metadata record between chunks), for bag.recover."""
        self._writer.set_custom_data(key, str(value))
        if self.storage == "mcap":
            self._writer.storage.bio.write(metadata_record(CUSTOM_DATA_RECORD,
                                                           self._writer.custom_data))

    def write(self, topic, t_ns, raw):
        conn = self._conns.get(topic) or self.add_topic(topic)
        if self._inline:
            self._write_mcap(conn, int(t_ns), raw)
        else:
            self._writer.write(conn, int(t_ns), raw)
        self.counts[topic] += 1

    def _write_mcap(self, conn, ts, data):
        """`rosbags`' Writer.write + McapWriter.write for an uncompressed MCAP bag, inlined: the
        same records and bookkeeping (tests/test_datagen_fast.py compares the files), without
        Writer.write's search of its connection list and the per-field BytesIO writes."""
        w = self._writer
        st = w.storage
        cid = conn.id
        if ts < st.message_start_time:
            st.message_start_time = ts
        if ts > st.message_end_time:
            st.message_end_time = ts
        st.channel_stats[cid] += 1
        chunk = st.chunk
        if ts < chunk.message_start_time:
            chunk.message_start_time = ts
        if ts > chunk.message_end_time:
            chunk.message_end_time = ts
        bio = chunk.bio
        chunk.msgs[cid].append((ts, bio.tell()))
        bio.write(_MSG_RECORD.pack(0x05, 22 + len(data), cid, 0, ts, ts))
        bio.write(data)
        if bio.tell() > 2**20:
            st.close_chunk()
        w.counts[cid] += 1
        if ts < w.min_timestamp:
            w.min_timestamp = ts
        if ts > w.max_timestamp:
            w.max_timestamp = ts

    def flush(self, sync=True):
        """Put everything received so far on disk (see module docstring). With sync=False
        only into the operating system's file (no fsync); returns the file descriptor to
        os.fsync (MCAP; else None), so that a caller can sync without holding up writes."""
        st = self._writer.storage
        if st is None:
            return None
        if self.storage != "mcap":
            st.conn.commit()
            return None
        if st.chunk.bio.tell():
            st.close_chunk()
        st.bio.flush()
        fd = st.bio.fileno()
        if sync:
            os.fsync(fd)
        return fd

    def close(self):
        if self._writer.storage is not None:
            self._writer.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
