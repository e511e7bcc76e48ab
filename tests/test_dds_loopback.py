"""DDS sockets: localhost-only discovery binds every interface; config/dds/loopback.xml binds loopback only.

Two processes of the interface probe under tools/env.sh: the talker's sockets are read from
/proc/net/udp{,6} and /proc/net/tcp{,6} (matched by the socket inodes of its open files), then the
listener must receive every message type from it.
"""
import os
import subprocess
import time

import pytest

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
pytestmark = [pytest.mark.process]


def _env_cmd(loopback, *args):
    pre = "GAZE_INTENT_DDS_LOOPBACK=1 " if loopback else "unset GAZE_INTENT_DDS_LOOPBACK; "
    return ["bash", "-c", pre + 'source "%s/tools/env.sh" && exec python -m gaze_intent_nodes.tools.interface_probe "$@"'
            % REPO, "probe"] + list(args)


def _env(domain):
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain))
    for k in ("GAZE_INTENT_ROOT", "FASTRTPS_DEFAULT_PROFILES_FILE", "FASTDDS_DEFAULT_PROFILES_FILE",
              "ROS_AUTOMATIC_DISCOVERY_RANGE"):
        env.pop(k, None)
    return env


def _ipv4(hexaddr):
    return ".".join(str(int(hexaddr[i:i + 2], 16)) for i in (6, 4, 2, 0))


def bound_addresses(pid):
    """(protocol, local address, port) of every socket the process holds."""
    inodes = set()
    for fd in os.listdir("/proc/%d/fd" % pid):
        try:
            link = os.readlink("/proc/%d/fd/%s" % (pid, fd))
        except OSError:
            continue
        if link.startswith("socket:["):
            inodes.add(link[8:-1])
    out = []
    for proto in ("udp", "udp6", "tcp", "tcp6"):
        with open("/proc/net/" + proto) as f:
            for line in f.readlines()[1:]:
                cols = line.split()
                if cols[9] in inodes:
                    addr, port = cols[1].split(":")
                    out.append((proto, _ipv4(addr) if len(addr) == 8 else addr, int(port, 16)))
    return out


def _talker_sockets(loopback, domain):
    """Start a talker; its sockets once its participant has opened the unicast ones; the process."""
    p = subprocess.Popen(_env_cmd(loopback, "talk", "--timeout", "120"), env=_env(domain))
    deadline = time.monotonic() + 60
    socks = []
    while time.monotonic() < deadline and p.poll() is None:
        socks = bound_addresses(p.pid)
        if len([s for s in socks if s[0] == "udp"]) >= 3:
            time.sleep(1.0)              # the participant's sockets are opened together; take all of them
            return bound_addresses(p.pid), p
        time.sleep(0.2)
    p.kill()
    raise AssertionError("the talker opened no DDS sockets (exit %s): %s" % (p.poll(), socks))


def _domain():
    return int(os.environ.get("ROS_DOMAIN_ID", "74"))


def test_localhost_discovery_still_binds_every_interface():
    """What the README's security note says: LOCALHOST alone is not loopback-only."""
    socks, p = _talker_sockets(False, _domain())
    try:
        assert any(addr != "127.0.0.1" for proto, addr, _ in socks if proto == "udp"), socks
    finally:
        p.terminate()
        p.wait(timeout=20)


def test_loopback_profile_binds_only_127_0_0_1_and_processes_still_talk():
    socks, p = _talker_sockets(True, _domain())
    try:
        assert socks
        assert all(addr == "127.0.0.1" for _, addr, _ in socks), \
            "sockets outside loopback with config/dds/loopback.xml: %s" % socks
        out = subprocess.run(_env_cmd(True, "listen", "--timeout", "60"), env=_env(_domain()),
                             capture_output=True, text=True, timeout=120)
        assert out.returncode == 0, out.stdout + out.stderr
    finally:
        p.terminate()
        p.wait(timeout=20)
