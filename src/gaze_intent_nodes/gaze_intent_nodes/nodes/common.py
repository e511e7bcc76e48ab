"""Helpers shared by every node: time stamps and the standard main()."""
import sys

import rclpy
from rclpy.executors import ExternalShutdownException


def stamp_to_sec(stamp):
    return stamp.sec + stamp.nanosec * 1e-9


def sec_to_stamp(t, stamp_cls=None):
    """builtin_interfaces/Time for a time in seconds."""
    if stamp_cls is None:
        from builtin_interfaces.msg import Time as stamp_cls
    ns = int(round(t * 1e9))
    return stamp_cls(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def run_node(node_factory, args=None):
    """The Jazzy main(): init, build the node, spin, clean shutdown on Ctrl-C/SIGTERM.

    A node that refuses its parameters or input files at start-up raises; that is
    reported as one clear line on stderr and exit code 2, not a traceback.
    """
    from .params import ParameterError

    rclpy.init(args=args)
    node = None
    code = 0
    try:
        node = node_factory()
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (ParameterError, OSError, ValueError) as exc:  # bad parameters or input files
        print("error: %s" % exc, file=sys.stderr)
        code = 2
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return code
