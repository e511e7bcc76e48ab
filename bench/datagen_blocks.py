"""Where the fast generator's time goes: CPU per block of one generated session.

Generates one session (an operator in a scene, N trials, seed 5) into a temporary
bag with SessionLoop, every component's entry points wrapped in a perf_counter
timer (~0.3 us per call, small against the blocks), and prints each block's time,
its share of the session and, with --aoi, the AoI analysis' internals per call.
Nested blocks are counted in their parents as well (e.g. scene_from_msg within
SessionLoop._arbitration_scene, ObjectView._rasterise within ObjectView.__init__).

    python bench/datagen_blocks.py [--scene lined_up] [--trials 6] [--operator op1] [--aoi]

The machine's noise (other jobs, the host) moves whole runs by 5-10 %: compare two
versions with interleaved runs and take the best of three. This is a profiling aid;
`make bench` (bench/run_all.py) has the benchmarks with their references.
"""
import argparse
import collections
import os
import shutil
import sys
import tempfile
import time
from time import perf_counter

sys.path[:0] = [os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "src", p)
                 for p in ("gaze_intent_core", "gaze_intent_nodes", "teleop_sim_node", "gaze_intent_experiments")]

ACC = collections.defaultdict(float)
CALLS = collections.Counter()


def timed(name, f):
    def g(*a, **k):
        t = perf_counter()
        try:
            return f(*a, **k)
        finally:
            ACC[name] += perf_counter() - t
            CALLS[name] += 1
    return g


def wrap_module_functions():
    """The message converters the loop imports (looked up at run())."""
    import teleop_sim_node.world.messages as wm
    import teleop_sim_node.nodes.synthetic_operator as so
    import teleop_sim_node.nodes.vr_teleop as vt
    import gaze_intent_nodes.messages.arbitration as an
    import gaze_intent_nodes.messages.operator as op
    import gaze_intent_nodes.messages.std as std
    for mod, names in ((wm, ["clock_to_msg", "gripper_pose_to_msg", "trial_event_to_msg", "command_from_msg"]),
                       (so, ["objects_from_scene", "percept_from_msgs"]),
                       (op, ["eye_to_msg", "hand_to_msg", "controller_joy_msg", "controller_pose_msg"]),
                       (vt, ["hand_sample_from_msg"]),
                       (an, ["command_to_msg", "state_to_msg", "scene_from_msg"]), (std, ["pose_arrays"])):
        for n in names:
            setattr(mod, n, timed(n, getattr(mod, n)))
    wm.SceneMsgBuilder.__call__ = timed("SceneMsgBuilder", wm.SceneMsgBuilder.__call__)


def wrap_aoi():
    import gaze_intent_core.aoi.analysis as A
    import gaze_intent_core.aoi.object_view as V
    import gaze_intent_core.aoi.scene as S
    import gaze_intent_nodes.eye_tracking as E
    for cls, names in ((V.ObjectView, ["__init__", "_rasterise", "occlude_static"]),
                       (A.AoiAnalyzer, ["_likelihoods", "analyze"]),
                       (E.EyeTrackerCore, ["analyze"]), (E.SimEyeSource, ["step"]),
                       (S.SceneDesc, ["__init__", "with_effector_pose"])):
        for n in names:
            setattr(cls, n, timed("%s.%s" % (cls.__name__, n), getattr(cls, n)))
    # the module-level functions the analysis calls by their names in its own modules
    V.rasterise = timed("rasterise", V.rasterise)
    A.occlude_each_other = timed("occlude_each_other", A.occlude_each_other)
    A.gaussian_profiles = timed("gaussian_profiles", A.gaussian_profiles)
    for mod, names in ((E, ["gaze_sample_to_msg", "aoi_to_msg", "objects_from_scene_msg"]),):
        # the eye tracker core calls its module's names (imported from messages.gaze)
        for n in names:
            setattr(mod, n, timed(n, getattr(mod, n)))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scene", default="lined_up")
    ap.add_argument("--trials", type=int, default=6)
    ap.add_argument("--operator", default="op1")
    ap.add_argument("--aoi", action="store_true", help="also the AoI analysis' internals")
    a = ap.parse_args(argv)
    from teleop_sim_node.world.protocol import Schedule
    from gaze_intent_nodes.bag.writer import BagWriter
    from gaze_intent_experiments.datagen.generate import profile_path
    from gaze_intent_experiments.datagen.loop import SessionLoop, SessionSpec

    wrap_module_functions()
    if a.aoi:
        wrap_aoi()
    tmp = tempfile.mkdtemp(prefix="datagen_blocks_")
    try:
        with BagWriter(os.path.join(tmp, "bag")) as w:
            loop = SessionLoop(SessionSpec(a.scene, profile_path(a.operator),
                                           Schedule.cycled(a.trials, [a.scene], 5).trials, 5, 1.0), writer=w)
            for obj, names in ((loop.world, ["step", "state", "set_command"]), (loop.protocol, ["update"]),
                               (loop.operator, ["update"]),
                               (loop.eye, ["tick", "set_scene", "set_gripper", "set_eye"]),
                               (loop.arbitrator, ["step", "set_scene", "set_gripper"]), (loop.vr, ["push", "sample"]),
                               (loop, ["_operator_objects", "_arbitration_scene"])):
                for n in names:
                    setattr(obj, n, timed("%s.%s" % (type(obj).__name__, n), getattr(obj, n)))
            loop.vr_noise = timed("TrackingNoise", loop.vr_noise)
            loop._serialize = timed("serialize (datagen.cdr)", loop._serialize)
            w.write = timed("BagWriter.write", w.write)
            c0, w0 = time.process_time(), perf_counter()
            loop.run()
            cpu, wall = time.process_time() - c0, perf_counter() - w0
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    print("%s, %s, %d trials: %.1f s of sim time, %.2f s CPU (%.3f s CPU per sim s), %.2f s wall"
          % (a.operator, a.scene, a.trials, loop.world.time, cpu, cpu / loop.world.time, wall))
    print("%-36s %8s %7s %8s %9s" % ("block", "s", "%", "calls", "us/call"))
    for k, v in sorted(ACC.items(), key=lambda kv: -kv[1]):
        print("%-36s %8.2f %6.1f%% %8d %9.1f" % (k, v, 100 * v / wall, CALLS[k], 1e6 * v / CALLS[k]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
