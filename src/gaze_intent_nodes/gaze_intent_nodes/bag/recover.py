"""Recover a bag whose recorder died (SIGKILL, power loss): MCAP only.

    python -m gaze_intent_nodes.bag.recover bags/session_X [--out PATH]

A killed recorder leaves an MCAP file without summary/footer and no
metadata.yaml, which rosbags refuses. This scans the file record by record,
keeps every complete chunk (what the recorder flushed), and writes a new,
complete bag next to it (default `<bag>_recovered`), never touching the original.
The new bag keeps what the recorder knew (bag.writer): each topic's offered QoS
from its Channel record and the custom_data from the last Metadata record that
BagWriter.set_metadata wrote.
"""
import argparse
import glob
import os
import struct
import sys


from .writer import CUSTOM_DATA_RECORD, OP_METADATA, BagWriter

MAGIC = b"\x89MCAP0\r\n"
OP_SCHEMA, OP_CHANNEL, OP_MESSAGE, OP_CHUNK = 0x03, 0x04, 0x05, 0x06


def _string(buf, off):
    (n,) = struct.unpack_from("<I", buf, off)
    return bytes(buf[off + 4:off + 4 + n]).decode("utf-8"), off + 4 + n


def _records(buf):
    off = 0
    while off + 9 <= len(buf):
        op = buf[off]
        (length,) = struct.unpack_from("<Q", buf, off + 1)
        if off + 9 + length > len(buf):
            return  # truncated record: the unflushed tail
        yield op, buf[off + 9:off + 9 + length]
        off += 9 + length


def _string_map(buf, off):
    (n,) = struct.unpack_from("<I", buf, off)
    off += 4
    end, out = off + n, {}
    while off < end:
        k, off = _string(buf, off)
        v, off = _string(buf, off)
        out[k] = v
    return out, off


def scan(mcap_path):
    """Yield ('channel', id, topic, msgtype, offered_qos), ('message', channel_id, log_time, data)
    and ('metadata', name, {key: value}) from complete records."""
    with open(mcap_path, "rb") as f:
        data = f.read()
    if not data.startswith(MAGIC):
        raise ValueError("%s: not an MCAP file (bad magic)" % mcap_path)
    schemas = {}

    def handle(op, rec):
        if op == OP_SCHEMA:
            (sid,) = struct.unpack_from("<H", rec, 0)
            name, _ = _string(rec, 2)
            schemas[sid] = name
        elif op == OP_CHANNEL:
            from rosbags.rosbag2.storage_mcap import get_qos

            cid, sid = struct.unpack_from("<HH", rec, 0)
            topic, off = _string(rec, 4)
            _encoding, off = _string(rec, off)
            (n,) = struct.unpack_from("<I", rec, off)
            return ("channel", cid, topic, schemas.get(sid),
                    get_qos(bytes(rec[off + 4:off + 4 + n])) or None)
        elif op == OP_METADATA:
            name, off = _string(rec, 0)
            return ("metadata", name, _string_map(rec, off)[0])
        elif op == OP_MESSAGE:
            cid, _seq, log_time, _pub = struct.unpack_from("<HIQQ", rec, 0)
            return ("message", cid, log_time, bytes(rec[22:]))
        return None

    for op, rec in _records(memoryview(data)[len(MAGIC):]):
        if op == OP_CHUNK:
            _start, _end, _usize, _crc = struct.unpack_from("<QQQI", rec, 0)
            comp, off = _string(rec, 28)
            (csize,) = struct.unpack_from("<Q", rec, off)
            body = rec[off + 8:off + 8 + csize]
            if comp == "zstd":
                from backports import zstd
                body = memoryview(zstd.decompress(bytes(body)))
            elif comp:
                raise ValueError("%s: chunk compression %r not supported" % (mcap_path, comp))
            for op2, rec2 in _records(body):
                item = handle(op2, rec2)
                if item:
                    yield item
        else:
            item = handle(op, rec)
            if item:
                yield item


def recover(bag, out=None):
    files = sorted(glob.glob(os.path.join(bag, "*.mcap")))
    if not files:
        raise FileNotFoundError("%s: no .mcap file to recover" % bag)
    out = out or bag.rstrip("/") + "_recovered"
    channels = {}
    n = 0
    with BagWriter(out) as w:
        for path in files:
            for item in scan(path):
                if item[0] == "channel":
                    _, cid, topic, msgtype, qos = item
                    channels[cid] = topic
                    w.add_topic(topic, msgtype, qos)
                elif item[0] == "metadata":
                    if item[1] == CUSTOM_DATA_RECORD:
                        for k, v in item[2].items():
                            w.set_metadata(k, v)
                else:
                    _, cid, t, raw = item
                    w.write(channels[cid], t, raw)
                    n += 1
    return out, n, dict(w.counts)


def main(argv=None):
    ap = argparse.ArgumentParser(description="Rebuild a readable bag from a killed recorder's "
                                 "MCAP file.")
    ap.add_argument("bag")
    ap.add_argument("--out", default=None)
    a = ap.parse_args(argv)
    try:
        out, n, counts = recover(a.bag, a.out)
    except (FileNotFoundError, FileExistsError, ValueError) as exc:
        print("recover: %s" % exc, file=sys.stderr)
        return 2
    print("recover: %d messages on %d topics -> %s" % (n, len(counts), out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
