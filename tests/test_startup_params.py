"""Bad start-up inputs per node: each is refused with one line naming the parameter (or the
file), integers are taken for doubles, unknown names are refused with close matches, and
rclpy's own parameters stay allowed (issue 14, "Tracebacks where users need one line" and
"Bad values taken silently").

In-process (rclpy parameter_overrides) for the bulk of the matrix; as real processes through
scripts/<node>.sh for what only the command line shows (the params file and -p merged by rcl).
"""
import math
import os
import signal
import subprocess

import pytest

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
MODEL = os.path.join(REPO, "models", "semantic.npz")
OP1 = os.path.join(REPO, "config", "operators", "op1.yaml")


def _factory(name):
    if name == "intent_estimator":
        from gaze_intent_nodes.nodes.intent_estimator import IntentEstimatorNode
        return IntentEstimatorNode, {"model_file": MODEL}
    if name == "eye_tracker":
        from gaze_intent_nodes.nodes.eye_tracker import EyeTracker
        return EyeTracker, {}
    if name == "arbitration":
        from gaze_intent_nodes.nodes.arbitration import ArbitrationNode
        return ArbitrationNode, {}
    if name == "gripper_world":
        from teleop_sim_node.nodes.gripper_world import GripperWorldNode
        return GripperWorldNode, {}
    if name == "synthetic_operator":
        from teleop_sim_node.nodes.synthetic_operator import SyntheticOperator
        return SyntheticOperator, {"profile": OP1}
    if name == "vr_teleop":
        from teleop_sim_node.nodes.vr_teleop import VrTeleop
        return VrTeleop, {}
    raise KeyError(name)


def make(ros, name, **overrides):
    from rclpy.parameter import Parameter
    cls, base = _factory(name)
    params = dict(base, **overrides)
    return ros.add(cls(context=ros.context, parameter_overrides=[Parameter(k, value=v) for k, v in params.items()]))


NAN, INF = float("nan"), float("inf")

# (node, overrides, what the one line must say)
BAD = [
    ("intent_estimator", {"kappa": "abc"}, "parameter 'kappa' must be a number, got 'abc'"),
    ("intent_estimator", {"kappa": NAN}, "parameter 'kappa' must be a finite number, got nan"),
    ("intent_estimator", {"kappa": INF}, "parameter 'kappa' must be a finite number"),
    ("intent_estimator", {"window_s": "abc"}, "parameter 'window_s' must be a number"),
    ("intent_estimator", {"window_s": NAN}, "parameter 'window_s' must be in"),
    ("intent_estimator", {"window_s": 1e9}, "parameter 'window_s' must be in"),
    ("intent_estimator", {"rate_hz": INF}, "parameter 'rate_hz' must be in"),
    ("intent_estimator", {"rate_hz": 0.0}, "parameter 'rate_hz' must be in"),
    ("intent_estimator", {"poll_period_s": NAN}, "parameter 'poll_period_s' must be finite"),
    ("intent_estimator", {"poll_period_s": -INF}, "parameter 'poll_period_s' must be finite"),
    ("intent_estimator", {"model_kind": 1}, "parameter 'model_kind' must be a string, got 1"),
    ("intent_estimator", {"model_file": True}, "parameter 'model_file' must be a string"),
    ("intent_estimator", {"kapa": 1.0}, "parameter 'kapa' is not a parameter of this node (did you mean 'kappa'?)"),
    ("eye_tracker", {"rate_hz": INF}, "parameter 'rate_hz' must be in"),
    ("eye_tracker", {"rate_hz": 1e7}, "parameter 'rate_hz' must be in"),
    ("eye_tracker", {"sigma_deg": NAN}, "parameter 'sigma_deg' must be finite and > 0"),
    ("eye_tracker", {"min_confidence": NAN}, "parameter 'min_confidence' must be in [0, 1]"),
    ("eye_tracker", {"drift_tau_s": INF}, "parameter 'drift_tau_s' must be finite"),
    ("eye_tracker", {"latency_s": 1e6}, "parameter 'latency_s' must be in [0, 1]"),
    ("eye_tracker", {"seed": 1.5}, "parameter 'seed' must be an integer, got 1.5"),
    ("eye_tracker", {"seed": -1}, "parameter 'seed' must be finite and >= 0"),
    ("eye_tracker", {"cylinder_sides": 2}, "parameter 'cylinder_sides' must be in [3, 256]"),
    ("eye_tracker", {"rate_hzz": 100.0}, "parameter 'rate_hzz' is not a parameter of this node (did you mean 'rate_hz'"),
    ("gripper_world", {"real_time_factor": INF}, "parameter 'real_time_factor' must be finite and > 0, got inf"),
    ("gripper_world", {"real_time_factor": NAN}, "parameter 'real_time_factor' must be finite and > 0"),
    ("gripper_world", {"time_step": NAN}, "parameter 'time_step' must be in"),
    ("gripper_world", {"publish_rate": "fast"}, "parameter 'publish_rate' must be a number, got 'fast'"),
    ("gripper_world", {"rest_duration": INF}, "parameter 'rest_duration' must be finite"),
    ("gripper_world", {"exit_grace_s": NAN}, "parameter 'exit_grace_s' must be finite"),
    ("gripper_world", {"start_timeout_s": INF}, "parameter 'start_timeout_s' must be finite"),
    ("gripper_world", {"schedule_scenes": [1, 2]}, "parameter 'schedule_scenes' must be a non-empty list of strings"),
    ("gripper_world", {"exit_when_done": 1}, "parameter 'exit_when_done' must be true or false, got 1"),
    ("gripper_world", {"rest_duratoin": 2.0}, "parameter 'rest_duratoin' is not a parameter of this node "
                                              "(did you mean 'rest_duration'?)"),
    ("gripper_world", {"scene": "/nonexistent/scene.yaml"}, "scene file /nonexistent/scene.yaml: no such file"),
    ("arbitration", {"alpha_max": NAN}, "parameter 'alpha_max' must be a finite number"),
    ("arbitration", {"near_m": INF}, "parameter 'near_m' must be a finite number"),
    ("arbitration", {"max_speed": "fast"}, "parameter 'max_speed' must be a number, got 'fast'"),
    ("arbitration", {"mode": 3}, "parameter 'mode' must be a string, got 3"),
    ("arbitration", {"workspace_min": [0.0, NAN, 0.0]}, "parameter 'workspace_min' must be 3 finite numbers"),
    ("arbitration", {"confidence_treshold": 0.5}, "(did you mean 'confidence_threshold'"),
    ("synthetic_operator", {"rate_hz": NAN}, "parameter 'rate_hz' must be in"),
    ("synthetic_operator", {"seed": "x"}, "parameter 'seed' must be an integer, got 'x'"),
    ("synthetic_operator", {"profile": 5}, "parameter 'profile' must be a string"),
    ("vr_teleop", {"latency_s": NAN}, "parameter 'latency_s' must be in [0, 1]"),
    ("vr_teleop", {"position_noise_m": INF}, "parameter 'position_noise_m' must be in"),
    ("vr_teleop", {"rate_hz": "x"}, "parameter 'rate_hz' must be a number"),
]


@pytest.mark.parametrize("node, overrides, message", BAD,
                         ids=["%s-%s" % (n, "-".join("%s=%r" % kv for kv in o.items())) for n, o, _ in BAD])
def test_bad_parameter_is_refused_naming_it(ros, node, overrides, message):
    from gaze_intent_nodes.params import ParameterError
    with pytest.raises((ParameterError, ValueError, OSError)) as err:
        make(ros, node, **overrides)
    text = str(err.value)
    assert message in text and "\n" not in text
    if isinstance(err.value, ParameterError):
        assert text.startswith("node %s: parameter '" % node)


# integers where a double is declared are what users type: taken, as doubles
INTS = [("intent_estimator", "window_s", 1), ("intent_estimator", "kappa", -2), ("intent_estimator", "rate_hz", 100),
        ("gripper_world", "rest_duration", 2), ("gripper_world", "real_time_factor", 3), ("eye_tracker", "rate_hz", 100),
        ("arbitration", "max_speed", 1), ("vr_teleop", "latency_s", 0), ("synthetic_operator", "rate_hz", 100)]


@pytest.mark.parametrize("node, name, value", INTS, ids=["%s-%s" % (n, p) for n, p, _ in INTS])
def test_an_integer_is_taken_for_a_double(ros, node, name, value):
    from rclpy.parameter import Parameter
    n = make(ros, node, **{name: value})
    p = n.get_parameter(name)
    assert p.type_ == Parameter.Type.DOUBLE and p.value == float(value) and isinstance(p.value, float)


def test_an_integer_list_is_taken_for_a_double_list(ros):
    n = make(ros, "arbitration", workspace_min=[-1, -1, 0])
    assert n.get_parameter("workspace_min").value == [-1.0, -1.0, 0.0]


def test_rclpy_builtins_stay_allowed(ros):
    n = make(ros, "vr_teleop", use_sim_time=True, start_type_description_service=False,
             **{"qos_overrides./teleop/controller/pose.publisher.depth": 10})
    assert n.get_parameter("use_sim_time").value is True


def test_later_set_takes_an_integer_and_refuses_inf(ros):
    """`ros2 param set /gripper_world real_time_factor 2` sends an integer; .inf must not reach the timer."""
    from rcl_interfaces.msg import Parameter as ParameterMsg, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters

    world = make(ros, "gripper_world")
    client = ros.node("param_client").create_client(SetParameters, "/gripper_world/set_parameters")
    assert ros.spin_until(client.service_is_ready, 20.0)

    def set_rtf(value):
        v = ParameterValue(type=ParameterType.PARAMETER_INTEGER, integer_value=value) if isinstance(value, int) \
            else ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=value)
        fut = client.call_async(SetParameters.Request(parameters=[ParameterMsg(name="real_time_factor", value=v)]))
        assert ros.spin_until(fut.done, 20.0)
        return fut.result().results[0]

    period = world.timer.timer_period_ns
    r = set_rtf(2)
    assert r.successful, r.reason
    assert world.get_parameter("real_time_factor").value == 2.0
    assert world.timer.timer_period_ns == pytest.approx(period / 2, rel=1e-6)
    for bad in (INF, NAN, -1.0):
        r = set_rtf(bad)
        assert not r.successful and "real_time_factor" in r.reason
    assert world.get_parameter("real_time_factor").value == 2.0
    assert world.timer.timer_period_ns == pytest.approx(period / 2, rel=1e-6)


CONFIGS = ["eye_tracker", "arbitration", "intent_estimator", "gripper_world", "synthetic_operator", "vr_teleop"]


@pytest.mark.parametrize("node", CONFIGS)
def test_config_file_declares_only_what_the_node_declares(ros, node, monkeypatch):
    """The node started with its config/<node>.yaml (what scripts/<node>.sh passes) takes every key."""
    monkeypatch.chdir(REPO)     # the files' paths (models/, config/operators/) are relative to the repo
    cls, _ = _factory(node)
    n = ros.add(cls(context=ros.context,
                    cli_args=["--ros-args", "--params-file", os.path.join(REPO, "config", node + ".yaml")]))
    from gaze_intent_experiments.datagen.loop import node_params
    for key, value in node_params(node).items():
        got = n.get_parameter(key).value
        if isinstance(value, float) and math.isnan(value):
            continue
        assert got == value or list(got) == list(value), key


# -- through scripts/<node>.sh, as a user runs them ------------------------------------------------

def run_script(script, *args, timeout=120):
    """Run scripts/<script> --ros-args ARGS from the repo root; (exit code, stderr) once it ends."""
    p = subprocess.Popen([os.path.join(REPO, "scripts", script), "--ros-args", *args], cwd=REPO,
                         stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, start_new_session=True)
    try:
        _, err = p.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        os.killpg(p.pid, signal.SIGKILL)
        p.communicate()
        pytest.fail("scripts/%s %s was not refused: still running after %d s" % (script, " ".join(args), timeout))
    return p.returncode, err


def damaged_model(tmp_path):
    """models/semantic.npz with one byte of its metadata.json's deflated data flipped."""
    import zipfile
    data = bytearray(open(MODEL, "rb").read())
    with zipfile.ZipFile(MODEL) as zf:
        info = zf.getinfo("metadata.json")
    h = info.header_offset
    start = h + 30 + int.from_bytes(data[h + 26:h + 28], "little") + int.from_bytes(data[h + 28:h + 30], "little")
    data[start + info.compress_size // 2] ^= 0xFF
    path = tmp_path / "damaged.npz"
    path.write_bytes(bytes(data))
    return str(path)


def random_file(tmp_path, name):
    path = tmp_path / name
    path.write_bytes(bytes(range(256)) * 8)
    return str(path)


def params_file(tmp_path, line):
    path = tmp_path / "params.yaml"
    path.write_text("/**:\n  ros__parameters:\n    %s\n" % line)
    return str(path)


# (script, -p arguments (a function of tmp_path), what the one stderr line must say)
SCRIPT_CASES = [
    # a string for a double: rcl kept the params file's 0.0 and the node ran with it
    ("intent_estimator.sh", lambda d: ["-p", "kappa:=abc"], "parameter 'kappa' must be a number, got 'abc'"),
    ("intent_estimator.sh", lambda d: ["-p", "kappa:=nan"], "parameter 'kappa' must be a finite number"),
    ("intent_estimator.sh", lambda d: ["-p", "kapa:=1.0"], "parameter 'kapa' is not a parameter of this node "
                                                           "(did you mean 'kappa'?)"),
    # an integer for a double is taken: the node goes on to refuse the damaged model file (a zlib.error before)
    ("intent_estimator.sh", lambda d: ["-p", "window_s:=1", "-p", "model_file:=%s" % damaged_model(d)],
     "metadata.json is damaged (zlib.error"),
    # the fused estimator's own parameter, declared once model_kind is known: taken, so the node
    # goes on to refuse the file it names (it was refused as an unknown name before)
    ("intent_estimator.sh", lambda d: ["-p", "model_kind:=fused", "-p", "model_file:=models/fused.npz",
                                       "-p", "prior_file:=%s" % random_file(d, "prior.npz")],
     "prior.npz: file"),
    ("intent_estimator.sh", lambda d: ["-p", "model_kind:=fused", "-p", "model_file:=models/fused.npz",
                                       "-p", "prior_file:=5"], "parameter 'prior_file' must be a string, got 5"),
    ("gripper_world.sh", lambda d: ["-p", "real_time_factor:=.inf"], "parameter 'real_time_factor' must be finite"),
    ("gripper_world.sh", lambda d: ["-p", "rest_duration:=2", "-p", "scene:=%s" % random_file(d, "scene.yaml")],
     "scene.yaml: not a text file"),
    ("synthetic_operator.sh", lambda d: ["-p", "profile:=%s" % random_file(d, "profile.yaml")],
     "profile.yaml: not a text file"),
    ("eye_tracker.sh", lambda d: ["-p", "rate_hz:=fast"], "parameter 'rate_hz' must be a number, got 'fast'"),
    ("arbitration.sh", lambda d: ["-p", "alpha_max:=.nan"], "parameter 'alpha_max' must be a finite number"),
    ("vr_teleop.sh", lambda d: ["-p", "latency_s:=true"], "parameter 'latency_s' must be a number, got True"),
    ("bag_recorder.sh", lambda d: ["-p", "flush_interval_s:=.inf", "-p", "output:=%s" % (d / "bag")],
     "parameter 'flush_interval_s' must be finite"),
    ("bag_player.sh", lambda d: ["-p", "rate:=nan", "-p", "bag:=%s" % d], "parameter 'rate' must be finite"),
    ("bag_player.sh", lambda d: ["-p", "loop:=1", "-p", "bag:=%s" % d], "parameter 'loop' must be true or false, got 1"),
    ("bag_player.sh", lambda d: [], "parameter 'bag' must name a bag (-p bag:=bags/NAME)"),
    # a misspelt key in a params file of the user's: refused naming the file
    ("intent_estimator.sh", lambda d: ["--params-file", params_file(d, "kapa: 1.0")],
     "parameter 'kapa' is not a parameter of this node (did you mean 'kappa'?) (in "),
    # rclpy's own parameter, declared before the node's: the file's true was kept over -p's 1
    ("intent_estimator.sh", lambda d: ["-p", "use_sim_time:=1"], "parameter 'use_sim_time' must be true or false, got 1"),
    # beyond int64: rcl reads a double; declaring the integer raised SystemError in the parameter event
    ("eye_tracker.sh", lambda d: ["-p", "seed:=99999999999999999999"], "parameter 'seed' must be an integer, got 1e+20"),
]


@pytest.mark.process
@pytest.mark.parametrize("script, args, message", SCRIPT_CASES,
                         ids=["%s-%d" % (c[0][:-3], i) for i, c in enumerate(SCRIPT_CASES)])
def test_script_refuses_bad_input_in_one_line(tmp_path, script, args, message):
    code, err = run_script(script, *args(tmp_path))
    # pybullet's import prints its build time on stderr (C code): not ours, not an error
    lines = [ln for ln in err.splitlines() if ln.strip() and not ln.startswith("pybullet build time")]
    assert code == 2 and "Traceback" not in err, err
    assert len(lines) == 1 and lines[0].startswith("error: ") and message in lines[0], err


# -- the command line as rcl reads it (nodes/params.command_line_values) ---------------------------

class _Named:
    def __init__(self, name, fqn):
        self._name, self._fqn = name, fqn

    def get_name(self):
        return self._name

    def get_fully_qualified_name(self):
        return self._fqn


def test_command_line_last_value_wins_with_rcls_typing(tmp_path):
    from gaze_intent_nodes.params import command_line_values

    f = tmp_path / "p.yaml"
    f.write_text("/**:\n  ros__parameters:\n    kappa: 0.0\n    seed: 1\n    nested:\n      x: 1e-3\n"
                 "other:\n  ros__parameters:\n    kappa: 9.0\n"
                 "/ns/*:\n  ros__parameters:\n    rate_hz: 5.0\n")
    node = _Named("est", "/ns/est")
    argv = ["prog", "--ros-args", "--params-file", str(f), "-p", "kappa:=abc", "-p", "other:seed:=7",
            "-p", "est:mode:='off'", "--param", "hex:=0x10", "-p", "octal:=010", "-p", "inf:=.inf", "-p", "nan:=nan",
            "-p", "flag:=yes", "-p", "quoted:=\"1\"", "-p", "list:=[1, 2]", "-p", "names:=['a', b]", "--",
            "-p", "after:=1"]
    got = command_line_values(node, argv)
    assert got["kappa"] == "abc" and got["seed"] == 1 and got["nested.x"] == 1e-3 and got["rate_hz"] == 5.0
    assert got["mode"] == "off" and got["hex"] == 16 and got["octal"] == 8 and got["inf"] == float("inf")
    assert math.isnan(got["nan"]) and got["flag"] is True and got["quoted"] == "1"
    assert got["list"] == [1, 2] and got["names"] == ["a", "b"]
    assert "after" not in got                                  # after '--': not a ROS argument
    # a params file after -p wins in turn
    got = command_line_values(node, ["prog", "--ros-args", "-p", "kappa:=abc", "--params-file", str(f)])
    assert got["kappa"] == 0.0


@pytest.mark.process
@pytest.mark.slow
def test_graph_takes_an_integer_rest(tmp_path):
    """The probe of issue 14: `scripts/graph.sh --rest 2` raised InvalidParameterTypeException in the world."""
    bag = tmp_path / "rest2"
    r = subprocess.run([os.path.join(REPO, "scripts", "graph.sh"), "--trials", "1", "--rest", "2", "--scenes", "lined_up",
                        "--bag", str(bag)], cwd=REPO, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "Traceback" not in open(str(bag) + ".logs/gripper_world.log").read()


@pytest.mark.process
@pytest.mark.parametrize("content", [b"a: [1, 2\n", bytes(range(256)) * 2], ids=["bad-yaml", "random-bytes"])
def test_a_params_file_rcl_cannot_parse_is_one_line(tmp_path, content):
    """rcl refuses it inside rclpy.init (an RCLError traceback before): one 'error:' line naming the file.
    rcl also logs its own '[ERROR] ... [rcl]' line from C, which is not ours to silence."""
    bad = tmp_path / "params.yaml"
    bad.write_bytes(content)
    code, err = run_script("eye_tracker.sh", "--params-file", str(bad))
    ours = [ln for ln in err.splitlines() if ln.startswith("error: ")]
    assert code == 2 and "Traceback" not in err, err
    assert len(ours) == 1 and str(bad) in ours[0] and "params file" in ours[0], err
