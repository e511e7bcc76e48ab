"""Shared pytest fixtures.

ROS isolation (see shared/design/STYLE.md): every test session gets its own
ROS_DOMAIN_ID and localhost-only discovery, so parallel runs on one machine do
not see each other; every ROS test gets its own rclpy Context and executor.
rclpy is imported lazily so the pure-numpy suites run without a ROS environment.
"""
import os
import random
import signal
import time

import pytest

# The process tests send SIGINT to scripts and nodes as Ctrl-C in a terminal would. A suite started
# in the background of a non-interactive shell (`nohup make test &`) inherits SIGINT ignored, its
# children too, and a shell cannot trap a signal ignored at its entry: graph.sh would never hear the
# test's SIGINT. Children start with SIGINT at its default, as from a terminal.
if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)

# One domain per pytest process, chosen before any rclpy import in a test.
os.environ.setdefault("ROS_DOMAIN_ID", str(random.Random(os.getpid()).randint(1, 100)))
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.setdefault("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp")

REPO_ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


class RosTestEnv:
    """An isolated rclpy context with one SingleThreadedExecutor."""

    def __init__(self):
        import rclpy
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor

        self._rclpy = rclpy
        self.context = Context()
        rclpy.init(context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.nodes = []

    def node(self, name, **kwargs):
        """Create a plain helper node in this context and add it to the executor."""
        from rclpy.node import Node

        n = Node(name, context=self.context, **kwargs)
        return self.add(n)

    def add(self, node):
        self.nodes.append(node)
        self.executor.add_node(node)
        return node

    def spin_until(self, predicate, timeout_s=5.0, step_s=0.01):
        """Spin until predicate() is true; return True, or False at the deadline."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if predicate():
                return True
            self.executor.spin_once(timeout_sec=step_s)
        return bool(predicate())

    def spin_for(self, duration_s, step_s=0.01):
        """Spin for a duration (for negative checks: nothing should arrive)."""
        deadline = time.monotonic() + duration_s
        while time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=step_s)

    def close(self):
        for n in self.nodes:
            self.executor.remove_node(n)
            n.destroy_node()
        self.executor.shutdown()
        self._rclpy.try_shutdown(context=self.context)


@pytest.fixture
def ros():
    """Per-test isolated rclpy context + executor: `ros.node(...)`, `ros.spin_until(...)`."""
    env = RosTestEnv()
    try:
        yield env
    finally:
        env.close()


@pytest.fixture
def repo_root():
    return REPO_ROOT


def pytest_collection_modifyitems(config, items):
    """A module's EXPECTED_FAILURES ({'Class::test[id]': reason}) become strict xfails."""
    for item in items:
        listed = getattr(item.module, "EXPECTED_FAILURES", None)
        if not listed:
            continue
        reason = listed.get("%s::%s" % (item.cls.__name__ if item.cls else "", item.name))
        if reason:
            item.add_marker(pytest.mark.xfail(reason=reason, strict=True))


@pytest.fixture
def cpu_hogs():
    """As many busy processes as the machine has cores, for the duration of the test: the load a
    CI run beside other work sees (callbacks come late, a signal often lands inside one)."""
    import subprocess

    hogs = [subprocess.Popen(["bash", "-c", "while :; do :; done"]) for _ in range(os.cpu_count() or 2)]
    try:
        yield hogs
    finally:
        for h in hogs:
            h.kill()
            h.wait()
