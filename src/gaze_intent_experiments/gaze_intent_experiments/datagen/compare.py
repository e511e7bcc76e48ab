"""Compare two generated datasets (or two bags) message by message.

    python -m gaze_intent_experiments.datagen.compare A B [--tol 1e-9] [--max-report 20] [--skip
    TOPIC ...] [--aoi]

A and B are bag directories (`<dir>/metadata.yaml`) or dataset directories
holding bags (`<dir>/<bag>/metadata.yaml`, as `make dataset` writes them). For
each pair of bags it checks that the topics, their types, definitions and offered
QoS, the message counts and metadata.yaml (but for file names) agree, then walks
both bags in log-time order and requires the same topic and timestamp for every
message and the same content: byte-identical CDR passes at once, otherwise both
are deserialised with the project's typestore (bag.schema) and compared field by
field, floats within `tol` (absolute, or relative for large values; --tol 0:
exactly), everything else exactly. (rclpy leaves CDR alignment padding
uninitialised, so two runs of the same generator differ in bytes, not in content.)

Used to prove that a speed-up of the generator left its output unchanged
(tests/test_datagen_fast.py runs it on a small generation). Exit 0: equal.

`--skip TOPIC`: that topic's messages still need the same count, order and
timestamps, but not the same content (to show that a change touched only the
topics it should). `--aoi`: also the size of the differences of /gaze/aoi, per
bag and over all: max and mean absolute difference of the likelihoods and
visible fractions over all AoI values of the valid samples, and how many samples
differ at all (docs/GRIPPER_GEOMETRY.md).
"""
import argparse
import math
import os
import sys

import numpy as np

from gaze_intent_nodes.bag.schema import GAZE_AOI


class Difference(Exception):
    pass


def bag_dirs(root):
    """{name: bag dir} of a bag or a dataset directory."""
    if os.path.isfile(os.path.join(root, "metadata.yaml")):
        return {os.path.basename(os.path.normpath(root)): root}
    out = {}
    for name in sorted(os.listdir(root)):
        d = os.path.join(root, name)
        if os.path.isfile(os.path.join(d, "metadata.yaml")):
            out[name] = d
    if not out:
        raise FileNotFoundError("%s holds no rosbag2 bag (no metadata.yaml)" % root)
    return out


def _qos_tuple(q):
    return (q.history, q.depth, q.reliability, q.durability, q.deadline, q.lifespan, q.liveliness,
            q.liveliness_lease_duration, q.avoid_ros_namespace_conventions)


def _metadata(bag):
    """metadata.yaml without the file names (a bag may be renamed)."""
    import yaml

    with open(os.path.join(bag, "metadata.yaml"), encoding="utf-8") as f:
        info = dict(yaml.safe_load(f).get("rosbag2_bagfile_information") or {})
    info.pop("relative_file_paths", None)
    info["files"] = [{k: v for k, v in x.items() if k != "path"} for x in info.get("files") or []]
    return info


def compare_values(a, b, tol, path="msg"):
    """Raise Difference naming the first field where a and b differ beyond tol."""
    if isinstance(a, (float, np.floating)) or isinstance(b, (float, np.floating)):
        fa, fb = float(a), float(b)
        if math.isnan(fa) and math.isnan(fb):
            return
        if fa == fb or abs(fa - fb) <= tol * max(1.0, abs(fa), abs(fb)):
            return
        raise Difference("%s: %r != %r (diff %.3g)" % (path, fa, fb, fa - fb))
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        xa, xb = np.asarray(a), np.asarray(b)
        if xa.shape != xb.shape:
            raise Difference("%s: shape %s != %s" % (path, xa.shape, xb.shape))
        if xa.dtype.kind in "fc" or xb.dtype.kind in "fc":
            fa, fb = xa.astype(float), xb.astype(float)
            bad = ~((fa == fb) | (np.abs(fa - fb) <= tol
                                  * np.maximum(1.0, np.maximum(np.abs(fa), np.abs(fb))))
                    | (np.isnan(fa) & np.isnan(fb)))
            if bad.any():
                i = int(np.flatnonzero(bad.ravel())[0])
                raise Difference("%s[%d]: %r != %r" % (path, i, fa.ravel()[i], fb.ravel()[i]))
        elif not np.array_equal(xa, xb):
            i = int(np.flatnonzero((xa != xb).ravel())[0])
            raise Difference("%s[%d]: %r != %r" % (path, i, xa.ravel()[i], xb.ravel()[i]))
        return
    if isinstance(a, (list, tuple)) or isinstance(b, (list, tuple)):
        if not isinstance(a, (list, tuple)) or not isinstance(b,
                                                              (list, tuple)) or len(a) != len(b):
            raise Difference("%s: %r != %r" % (path, a, b))
        for i, (x, y) in enumerate(zip(a, b)):
            compare_values(x, y, tol, "%s[%d]" % (path, i))
        return
    if hasattr(a, "__dataclass_fields__") or hasattr(a, "__slots__") and not isinstance(a,
                                                                                        (str,
                                                                                         bytes)):
        if type(a).__name__ != type(b).__name__:
            raise Difference("%s: type %s != %s" % (path, type(a).__name__, type(b).__name__))
        fields = getattr(a, "__dataclass_fields__", None) or a.__slots__
        for f in fields:
            if f == "__msgtype__":
                continue
            compare_values(getattr(a, f), getattr(b, f), tol, "%s.%s" % (path, f))
        return
    if a != b:
        raise Difference("%s: %r != %r" % (path, a, b))


def compare_bags(a_dir, b_dir, tol=1e-9, max_report=20, out=print, skip=()):
    """Differences (a list of texts, empty if equal) between two bags; also returns counts.
    Topics in `skip`: count, order and timestamps only."""
    from rosbags.rosbag2 import Reader

    from gaze_intent_nodes.bag.schema import typestore

    store = typestore()
    diffs = []
    stats = {"messages": 0, "identical": 0, "within_tol": 0, "skipped": 0}
    with Reader(a_dir) as ra, Reader(b_dir) as rb:
        ca = {c.topic: c for c in ra.connections}
        cb = {c.topic: c for c in rb.connections}
        if sorted(ca) != sorted(cb):
            diffs.append("topics differ: %s vs %s" % (sorted(ca), sorted(cb)))
            return diffs, stats
        for t in sorted(ca):
            x, y = ca[t], cb[t]
            if x.msgtype != y.msgtype:
                diffs.append("%s: type %s vs %s" % (t, x.msgtype, y.msgtype))
            if x.msgcount != y.msgcount:
                diffs.append("%s: %d vs %d messages" % (t, x.msgcount, y.msgcount))
            qa = [_qos_tuple(q) for q in x.ext.offered_qos_profiles]
            qb = [_qos_tuple(q) for q in y.ext.offered_qos_profiles]
            if qa != qb:
                diffs.append("%s: offered QoS %s vs %s" % (t, qa, qb))
            if x.ext.serialization_format != y.ext.serialization_format:
                diffs.append("%s: serialization %s vs %s"
                             % (t, x.ext.serialization_format, y.ext.serialization_format))
            if x.msgdef != y.msgdef or x.digest != y.digest:
                diffs.append("%s: message definition differs" % t)
        ma, mb = _metadata(a_dir), _metadata(b_dir)
        for key in sorted(set(ma) | set(mb)):
            if ma.get(key) != mb.get(key):
                diffs.append("metadata.yaml %s: %s vs %s" % (key, ma.get(key), mb.get(key)))
        if diffs:
            return diffs, stats
        ia, ib = ra.messages(), rb.messages()
        n = 0
        while True:
            ma, mb = next(ia, None), next(ib, None)
            if ma is None or mb is None:
                if ma is not None or mb is not None:
                    diffs.append("one bag ends after %d messages" % n)
                break
            (xa, ta, da), (xb, tb, db) = ma, mb
            if xa.topic != xb.topic or ta != tb:
                diffs.append("message %d: %s @ %d vs %s @ %d" % (n, xa.topic, ta, xb.topic, tb))
                break
            n += 1
            if da == db:
                stats["identical"] += 1
                continue
            if xa.topic in skip:
                stats["skipped"] += 1
                continue
            try:
                compare_values(store.deserialize_cdr(bytes(da), xa.msgtype),
                               store.deserialize_cdr(bytes(db), xb.msgtype), tol, xa.topic)
                stats["within_tol"] += 1
            except Difference as exc:
                diffs.append("message %d @ %d ns: %s" % (n - 1, ta, exc))
                if len(diffs) >= max_report:
                    break
        stats["messages"] = n
    return diffs, stats


def aoi_differences(a_dir, b_dir, topic=GAZE_AOI):
    """How far the AoI samples of two bags with the same samples are apart: {n (valid samples
    in both), differing (samples with any difference), lik_max, lik_sum, frac_max, frac_sum,
    values (AoI values compared), validity (samples valid in only one bag)}."""
    from rosbags.rosbag2 import Reader

    from gaze_intent_nodes.bag.schema import typestore

    store = typestore()
    st = {"n": 0, "differing": 0, "lik_max": 0.0, "lik_sum": 0.0, "frac_max": 0.0, "frac_sum": 0.0,
          "values": 0,
          "validity": 0}
    with Reader(a_dir) as ra, Reader(b_dir) as rb:
        ia = ra.messages([c for c in ra.connections if c.topic == topic])
        ib = rb.messages([c for c in rb.connections if c.topic == topic])
        for (ca, ta, da), (cb, tb, db) in zip(ia, ib):
            if ta != tb:
                raise Difference("%s: %s @ %d vs %s @ %d" % (topic, a_dir, ta, b_dir, tb))
            ma = store.deserialize_cdr(bytes(da), ca.msgtype)
            mb = store.deserialize_cdr(bytes(db), cb.msgtype)
            if ma.valid != mb.valid:
                st["validity"] += 1
                continue
            if not ma.valid:
                continue
            dl = np.abs(np.asarray(ma.likelihoods, float) - np.asarray(mb.likelihoods, float))
            df = np.abs(np.asarray(ma.visible_fraction, float)
                        - np.asarray(mb.visible_fraction, float))
            st["n"] += 1
            st["values"] += len(dl)
            if len(dl):
                st["differing"] += bool(dl.any() or df.any())
                st["lik_max"] = max(st["lik_max"], float(dl.max()))
                st["frac_max"] = max(st["frac_max"], float(df.max()))
                st["lik_sum"] += float(dl.sum())
                st["frac_sum"] += float(df.sum())
    return st


def _aoi_line(name, st):
    v = max(st["values"], 1)
    return ("%s: /gaze/aoi %d valid samples, %d differ; likelihood |diff| max %.3g mean %.3g; "
            "visible fraction |diff| max %.3g mean %.3g; valid in one only: %d" % (
                name, st["n"], st["differing"], st["lik_max"], st["lik_sum"] / v, st["frac_max"],
                st["frac_sum"] / v,
                st["validity"]))


def compare_datasets(a, b, tol=1e-9, max_report=20, out=print, skip=(), aoi=False):
    """0 if every bag of a equals its namesake in b (and no bag is missing), else 1."""
    da, db = bag_dirs(a), bag_dirs(b)
    bad = 0
    if sorted(da) != sorted(db):
        out("bags differ: %s vs %s" % (sorted(da), sorted(db)))
        bad = 1
    total = None
    for name in sorted(set(da) & set(db)):
        diffs, st = compare_bags(da[name], db[name], tol, max_report, skip=skip)
        if diffs:
            bad = 1
            out("%s: DIFFERENT" % name)
            for d in diffs[:max_report]:
                out("  " + d)
        else:
            out("%s: equal, %d messages (%d byte-identical, %d within %.0e%s)" % (
                name, st["messages"], st["identical"], st["within_tol"], tol,
                ", %d of %s not compared" % (st["skipped"], "/".join(skip)) if skip else ""))
        if aoi:
            a_st = aoi_differences(da[name], db[name])
            out("  " + _aoi_line(name, a_st))
            if total is None:
                total = a_st
            else:
                for k, v in a_st.items():
                    total[k] = max(total[k], v) if k.endswith("_max") else total[k] + v
    if total is not None:
        out(_aoi_line("all bags", total))
    return bad


def main(argv=None):
    ap = argparse.ArgumentParser(description="Compare two generated datasets or bags message by "
                                 "message.")
    ap.add_argument("a")
    ap.add_argument("b")
    ap.add_argument("--tol", type=float, default=1e-9,
                    help="float tolerance (absolute, relative above 1)")
    ap.add_argument("--max-report", type=int, default=20)
    ap.add_argument("--skip", action="append", default=[], metavar="TOPIC",
                    help="compare only count, order and timestamps of this topic's messages "
                    "(repeatable)")
    ap.add_argument("--aoi", action="store_true",
                    help="also report the size of the /gaze/aoi differences")
    a = ap.parse_args(argv)
    return compare_datasets(a.a, a.b, a.tol, a.max_report, skip=tuple(a.skip), aoi=a.aoi)


if __name__ == "__main__":
    sys.exit(main())
