"""Helpers shared by every node: time stamps, queued messages and the standard main()."""
import os
import re
import sys
import threading
import time

import rclpy
from rclpy.executors import ExternalShutdownException

from .diagnostics import seen_by


def clock_s(node):
    """The node's clock in seconds (sim time under use_sim_time), or None while a sim clock has
    not started (it reads 0 until the first /clock): a reference for checking stamps and rate
    limits."""
    ns = node.get_clock().now().nanoseconds
    return ns * 1e-9 if ns > 0 else None


def take_pending(sub):
    """The next message already queued on subscription `sub`, or None; never blocks.

    rclpy's executor wakes up, builds a wait set and dispatches once per
    message (about 0.3 ms of CPU per message here): at device rates (1 kHz) that
    alone fills a core. A callback that calls this until None handles a burst in
    one wake-up; the messages come in the order DDS delivers them, as with the
    executor. Uses the subscription handle's take, as the executor does, and
    reports the message info to the node's diagnostics (gaze_intent_nodes.diagnostics), which
    count losses by the publisher's sequence numbers.
    """
    with sub.handle:
        got = sub.handle.take_message(sub.msg_type, sub.raw)
    if got is None:
        return None
    seen = seen_by(sub)
    if seen is not None:
        seen(got[1])
    return got[0]


def serve_queued(msg, sub, handle, before=None, limit=200, poll_s=0.0, idle_polls=3, budget_s=0.05,
                 ok=None):
    """handle(msg), then every message already queued on `sub`; returns to the executor after
    `limit` messages or `budget_s` seconds, so other entities (parameter services) get their turn.

    For a subscription callback at device rates: one executor wake-up serves a
    burst. `before(msg)` runs before each message (e.g. to take the Joy states
    queued on another subscription first). What is left stays queued and the
    executor calls back.

    With `poll_s` > 0 the callback also waits for the next messages of a fast
    stream: it sleeps `poll_s` and takes again, up to `idle_polls` times in a
    row without a message, instead of paying the executor's wake-up (about
    0.3 ms of CPU) per message; a sample then waits at most about `poll_s`.
    Worth it only when messages come faster than the wake-up cost (1 kHz);
    `ok()` false (shutdown) ends the wait at once.
    """
    served = 0
    t_end = time.monotonic() + budget_s
    while msg is not None:
        if before is not None:
            before(msg)
        handle(msg)
        served += 1
        if served >= limit or time.monotonic() > t_end:
            break
        msg = take_pending(sub)
        for _ in range(idle_polls if (msg is None and poll_s > 0) else 0):
            if ok is not None and not ok():
                break
            time.sleep(poll_s)
            if (msg := take_pending(sub)) is not None:
                break
    return served


_stop_signal = []      # the SIGINT/SIGTERM run_node received, if any


def shutdown_requested():
    """True once run_node got SIGINT or SIGTERM: a callback that runs long (bag_player's
    playback) returns early; the executor stops after the callback that runs."""
    return bool(_stop_signal)


def _on_stop_signal(signum, _frame):
    _stop_signal.append(signum)


# Fast DDS 2.14 can deadlock while it destroys a reader's or writer's timers (deadline,
# liveliness, heartbeat): ResourceEvent::unregister_timer waits for the participant's event
# thread, which waits on a send lock (eProsima/Fast-DDS#6193, #6502; tests/test_shutdown.py's
# CI failure, reproduced by bench/fastdds_teardown_hang.py). A teardown that has not finished
# after this long ends the process instead of hanging it. The bound also covers the node's own
# cleanup in destroy_node (the recorder closing its bag, the world's abort events), which
# normally takes well under a second, and stays under tests/test_shutdown.py's 30 s.
TEARDOWN_S = 20.0


def _exit_if_teardown_hangs(done, name, code, timeout_s):
    """On its own thread: if `done` is not set within `timeout_s`, one line on stderr and
    os._exit(code). The main thread releases the GIL while it waits inside the DDS, so this
    thread runs."""
    if done.wait(timeout_s):
        return
    sys.stderr.write("warning: %s: the DDS teardown did not finish within %.0f s (a Fast DDS "
                     "timer deadlock); exiting without it\n" % (name, timeout_s))
    sys.stderr.flush()
    os._exit(code)


def run_node(node_factory, args=None, poll_s=0.1):
    """The Jazzy main(): init, build the node, spin, clean shutdown on Ctrl-C/SIGTERM.

    SIGINT and SIGTERM only ask the spin loop to stop (rclpy's own handler is off):
    the loop ends after the callback that runs, then the node is destroyed (the
    recorder closes its bag, the world publishes its abort events) while the
    context is still valid, and only then is rclpy shut down. rclpy's handler
    shuts the context down at once instead, so a timer that fires in between
    publishes into a dead context (RCLError tracebacks) and destroy_node cannot
    publish. The executor waits at most `poll_s` at a time, so a signal is seen
    within that (Python runs signal handlers only between bytecodes, not inside
    the wait).

    A node that refuses its parameters or input files at start-up raises; that is
    reported as one clear line on stderr and exit code 2, not a traceback.
    """
    import faulthandler
    import signal

    from rclpy.executors import SingleThreadedExecutor
    from rclpy.signals import SignalHandlerOptions

    from .params import ParameterError

    from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy

    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, _on_stop_signal)
    # SIGUSR1 prints every thread's Python stack to stderr (from C, so also while the main thread
    # is blocked in rcl or the DDS): how a node that does not stop is diagnosed
    # (tests/test_shutdown.py)
    faulthandler.register(signal.SIGUSR1, all_threads=True)
    try:
        rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    # rcl refuses its arguments, e.g. a --params-file that is not YAML
    except _rclpy.RCLError as exc:
        message = re.sub(r"\s*,? at \S+:\d+", "", str(exc)).replace("\n", " ").strip()
        print("error: %s" % message, file=sys.stderr)
        return 2
    node = executor = None
    code = 0
    try:
        node = node_factory()
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        while not _stop_signal and rclpy.ok():
            executor.spin_once(timeout_sec=poll_s)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (ParameterError, OSError, ValueError) as exc:  # bad parameters or input files
        print("error: %s" % exc, file=sys.stderr)
        code = 2
    finally:
        # every DDS entity goes while the watchdog runs, the participant too (destroying the
        # context), so that none is left for the interpreter's exit, when no thread runs
        done = threading.Event()
        name = node.get_name() if node is not None else "node"
        exit_code = code if sys.exc_info()[0] is None else 1
        threading.Thread(target=_exit_if_teardown_hangs, args=(done, name, exit_code, TEARDOWN_S),
                         daemon=True).start()
        if node is not None:
            node.destroy_node()
        if executor is not None:
            executor.shutdown(timeout_sec=0)
        rclpy.try_shutdown()
        rclpy.get_default_context().destroy()
        done.set()
        # done: a further signal must not kill the exiting interpreter (Python's finalization puts
        # a Python-level handler back to the default action, so a SIGTERM then would end a clean
        # stop "killed by signal"; an ignored signal stays ignored)
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, signal.SIG_IGN)
    return code
