"""Operator video of a recorded session: the screen the operator saw, with the gaze point,
the intention bars and alpha drawn on it (gaze_intent_nodes.live.video), as an MP4.

    python -m gaze_intent_nodes.tools.render_video BAG [--out FILE.mp4] [--fps 15] [--size 640x360]

Reads /world/scene, /world/gripper/pose, /gaze/sample, /intent/estimate and
/arbitration/state (whichever the bag has; the scene is required) and draws a
frame every 1/fps of bag time from the latest message of each. Only the
messages a frame uses are deserialised. The output defaults to BAG.mp4 beside
the bag and is never overwritten.
"""
import argparse
import os
import sys
import time

import cv2
from rosbags.rosbag2 import Reader

from gaze_intent_nodes.bag.schema import (ARBITRATION_STATE, GAZE_SAMPLE, INTENT_ESTIMATE,
                                          WORLD_GRIPPER_POSE, WORLD_SCENE, deserialize)
from gaze_intent_nodes.live.video import render_frame

TOPICS = (WORLD_SCENE, WORLD_GRIPPER_POSE, GAZE_SAMPLE, INTENT_ESTIMATE, ARBITRATION_STATE)


def frames(bag, fps=15.0, width=640, height=360):
    """Yield (bag time s, BGR frame) every 1/fps of bag time."""
    latest = {}                      # topic -> (msgtype, raw) of the newest message
    cache = {}                       # topic -> (raw, deserialised)
    step = int(round(1e9 / fps))
    with Reader(bag) as r:
        conns = [c for c in r.connections if c.topic in TOPICS]
        if not any(c.topic == WORLD_SCENE for c in conns):
            raise ValueError("%s: no /world/scene in the bag; nothing to draw" % bag)
        t0 = r.start_time
        t_next = t0

        def msg(topic):
            got = latest.get(topic)
            if got is None:
                return None
            if topic not in cache or cache[topic][0] is not got[1]:
                cache[topic] = (got[1], deserialize(got[1], got[0]))
            return cache[topic][1]

        for c, t, raw in r.messages(connections=conns):
            while t >= t_next:
                if WORLD_SCENE in latest:
                    grip = msg(WORLD_GRIPPER_POSE)
                    yield (t_next - t0) * 1e-9, render_frame(
                        msg(WORLD_SCENE), grip.pose if grip is not None else None,
                        msg(GAZE_SAMPLE),
                        msg(INTENT_ESTIMATE), msg(ARBITRATION_STATE), width, height,
                        (t_next - t0) * 1e-9)
                t_next += step
            latest[c.topic] = (c.msgtype, raw)


def render(bag, out, fps=15.0, width=640, height=360):
    """Write the MP4; returns the number of frames."""
    if os.path.exists(out):
        raise FileExistsError("%s exists; not overwritten" % out)
    writer = None
    n = 0
    try:
        for _, img in frames(bag, fps, width, height):
            if writer is None:
                writer = cv2.VideoWriter(out, cv2.VideoWriter_fourcc(*"mp4v"), fps,
                                         (width, height))
                if not writer.isOpened():
                    raise OSError("cannot write %s (OpenCV has no MP4 writer?)" % out)
            writer.write(img)
            n += 1
    finally:
        if writer is not None:
            writer.release()
    return n


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("bag")
    ap.add_argument("--out", help="MP4 file (default: BAG.mp4 beside the bag)")
    ap.add_argument("--fps", type=float, default=15.0)
    ap.add_argument("--size", default="640x360", help="WIDTHxHEIGHT in pixels")
    ap.add_argument("--png", help="also write the middle frame as this PNG")
    a = ap.parse_args(argv)
    try:
        width, height = (int(v) for v in a.size.lower().split("x"))
    except ValueError:
        print("render_video: --size %r is not WIDTHxHEIGHT" % a.size, file=sys.stderr)
        return 2
    out = a.out or a.bag.rstrip("/") + ".mp4"
    t = time.monotonic()
    try:
        n = render(a.bag, out, a.fps, width, height)
        if a.png:
            imgs = [img for _, img in frames(a.bag, a.fps, width, height)]
            cv2.imwrite(a.png, imgs[len(imgs) // 2])
    except (OSError, ValueError) as exc:
        print("render_video: %s" % exc, file=sys.stderr)
        return 2
    print("video: %s (%d frames at %g fps, %.1f s to render)"
          % (out, n, a.fps, time.monotonic() - t))
    return 0


if __name__ == "__main__":
    sys.exit(main())
