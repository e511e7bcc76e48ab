"""Every loader of a user's file names the file and the problem in one line (issue 14: a
random-bytes scene or profile gave an error that named no file)."""
import os

import pytest

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _scene(path):
    from teleop_sim_node.world.scene import load_scene
    return load_scene(str(path))


def _profile(path):
    from teleop_sim_node.operator.profile import load_profile
    return load_profile(str(path))


def _spec(path):
    from gaze_intent_experiments.datagen.generate import load_spec
    return load_spec(str(path))


def _training(path):
    from gaze_intent_experiments.intent.train import load_config
    return load_config(str(path))


def _node_params(path):
    from gaze_intent_experiments.datagen.loop import node_params
    return node_params(path.stem, str(path.parent))


LOADERS = {"scene": _scene, "profile": _profile, "spec": _spec, "training": _training, "node_params": _node_params}

CONTENTS = {
    "random bytes": bytes(range(256)) * 4,
    "latin-1 text": "name: caf\xe9\n".encode("latin-1"),
    "invalid YAML": b"a: [1, 2\nb: 3\n",
    "a tab": b"a:\n\t- b\n",
    "a list": b"- 1\n- 2\n",
    "a number": b"42\n",
}


def check_one_line(exc, path):
    text = str(exc)
    assert "\n" not in text, text
    assert str(path) in text, text
    assert isinstance(exc, (ValueError, OSError))    # what run_node and the CLIs report as one line


@pytest.mark.parametrize("content", list(CONTENTS), ids=list(CONTENTS))
@pytest.mark.parametrize("loader", list(LOADERS))
def test_bad_file_is_one_line_naming_it(tmp_path, loader, content):
    path = tmp_path / "eye_tracker.yaml"
    path.write_bytes(CONTENTS[content])
    with pytest.raises(Exception) as err:
        LOADERS[loader](path)
    check_one_line(err.value, path)


@pytest.mark.parametrize("loader", list(LOADERS))
def test_missing_file_and_directory(tmp_path, loader):
    (tmp_path / "a").mkdir()
    (tmp_path / "b" / "eye_tracker.yaml").mkdir(parents=True)
    for path in (tmp_path / "a" / "eye_tracker.yaml", tmp_path / "b" / "eye_tracker.yaml"):
        with pytest.raises(Exception) as err:
            LOADERS[loader](path)
        check_one_line(err.value, path)


@pytest.mark.parametrize("text, message", [
    ("name: x\noperators: [op1]\nscenes: {lined_up: 2}\nseed: 1\nrest: 2\n", "unknown key 'rest'"),
    ("name: x\noperators: op1\nscenes: {lined_up: 2}\nseed: 1\n", "'operators' must be a list"),
    ("name: x\noperators: [op1]\nscenes: {nowhere: 2}\nseed: 1\n", "scenes: no scene file"),
    ("name: x\noperators: [op1]\nscenes: {lined_up: 2.5}\nseed: 1\n", "scenes.lined_up must be a positive number"),
    ("name: x\noperators: [op1]\nscenes: {lined_up: 2}\nseed: 1.5\n", "'seed' must be an integer"),
    ("name: x\noperators: [op1]\nscenes: {lined_up: 2}\nseed: 1\nrest_s: .nan\n", "'rest_s' must be a number"),
    ("operators: [op1]\nscenes: {lined_up: 2}\nseed: 1\n", "missing key 'name'"),
])
def test_dataset_spec_keys(tmp_path, text, message):
    from gaze_intent_experiments.datagen.generate import SpecError, load_spec
    path = tmp_path / "spec.yaml"
    path.write_text(text)
    with pytest.raises(SpecError, match="dataset spec %s: .*%s" % (path, message)):
        load_spec(str(path))


@pytest.mark.parametrize("text, message", [
    ("restart: 3\n", "unknown key 'restart' \\(did you mean 'restarts'\\?\\)"),
    ("seed: 1.5\n", "seed must be an integer"),
    ("split: {train_trials: -1}\n", "split train_trials must be an integer >= 0"),
    ("split: {train_trials: 40, test_trials: {lined_up: {op1: 1.5}}}\n", "split test_trials.lined_up.op1 must be an integer"),
    ("kappa_calibration: median\n", "kappa_calibration must be 'paper' or null"),
    ("kappa: .nan\n", "kappa must be a finite number"),
    ("n_states: {naive: 5}\n", "n_states must be"),
    ("training_operators: op1\n", "training_operators must be a non-empty list"),
])
def test_training_config_keys(tmp_path, text, message):
    from gaze_intent_experiments.intent.train import load_config
    path = tmp_path / "training.yaml"
    path.write_text(text)
    with pytest.raises(ValueError, match="training config %s: %s" % (path, message)):
        load_config(str(path))


def test_shipped_files_load():
    from gaze_intent_experiments.datagen.generate import load_spec
    from gaze_intent_experiments.datagen.loop import node_params
    from gaze_intent_experiments.intent.train import DEFAULTS, load_config
    from teleop_sim_node.operator.profile import load_profile
    from teleop_sim_node.world.scene import load_scene

    cfg = os.path.join(REPO, "config")
    for name in os.listdir(os.path.join(cfg, "scenes")):
        load_scene(os.path.join(cfg, "scenes", name))
    for name in os.listdir(os.path.join(cfg, "operators")):
        load_profile(os.path.join(cfg, "operators", name))
    for name in os.listdir(os.path.join(cfg, "datasets")):
        load_spec(os.path.join(cfg, "datasets", name))
    assert set(load_config(os.path.join(cfg, "training.yaml"))) == set(DEFAULTS)
    for name in ("arbitration", "bag_player", "bag_recorder", "eye_tracker", "gripper_world", "intent_estimator",
                 "synthetic_operator", "vr_teleop"):
        assert node_params(name)["use_sim_time"] in (True, False)


def test_train_and_generate_clis_say_one_line(tmp_path, capsys):
    from gaze_intent_experiments.datagen.generate import main as generate
    from gaze_intent_experiments.intent.train import main as train

    bad = tmp_path / "bad.yaml"
    bad.write_bytes(bytes(range(256)))
    assert train(["--bags", str(tmp_path), "--models", str(tmp_path), "--config", str(bad)]) == 2
    assert generate(["--spec", str(bad), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 2 and all(str(bad) in line for line in err)
