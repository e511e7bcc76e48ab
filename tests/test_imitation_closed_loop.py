"""Closed loop (imitation.closed_loop): a policy drives the PyBullet gripper through the world's
trial protocol, and the scenes of the seed's conditions are what they say."""
import numpy as np
import pytest

torch = pytest.importorskip("torch")


def test_condition_scenes_add_and_remove_one_object_and_targets_stay_the_training_ones():
    from teleop_sim_node.world.scene import load_scene
    from gaze_intent_experiments.imitation.closed_loop import CONDITIONS, TARGETS, schedule

    n = {c: load_scene(s).n_pick for c, s in CONDITIONS.items()}
    assert n == {"train": 3, "distractor": 4, "removed": 2}
    for c in CONDITIONS:
        specs = schedule(c, 9, 1)
        assert len(specs) == 9 and all(s.pick < min(TARGETS, n[c]) for s in specs)
        assert len({(s.pick, s.place) for s in specs}) == min(9, min(TARGETS, n[c]) * 3)


@pytest.mark.slow
def test_an_untrained_policy_drives_the_gripper_and_the_protocol_judges_the_trial():
    """Untrained (seeded) MDN and policy, one trial with the distractor: the gripper moves under
    the policy's commands, the trial ends with an outcome and a failure reason, and the
    distractor is painted in its unseen colour."""
    from gaze_intent_experiments.imitation.closed_loop import DISTRACTOR_RGBA, run_trials
    from gaze_intent_core.imitation.runtime import PolicyDriver
    from gaze_intent_core.imitation.mdn import GazeMDN, NetConfig
    from gaze_intent_core.imitation.policy import GazePolicy, PolicyConfig

    torch.set_num_threads(1)
    torch.manual_seed(0)
    driver = PolicyDriver(GazeMDN(NetConfig()).eval(), GazePolicy(PolicyConfig()).eval())
    seen = []
    act = driver.act

    def spy(rgb, tcp, grasp):
        out = act(rgb, tcp, grasp)
        seen.append((rgb, np.array(tcp)))
        return out

    driver.act = spy
    res = run_trials(driver, "distractor", 1, 3)
    assert len(res) == 1
    r = res[0]
    assert r["condition"] == "distractor" and isinstance(r["success"], bool)
    assert r["success"] or r["failure"] != "none"
    assert len(seen) > 10 and seen[0][0].shape == (120, 160, 3)
    assert r["tcp_path_m"] > 0.01          # the policy's velocity moved the TCP
    # the distractor (table centre) shows its colour in the rendered view
    pink = np.array(DISTRACTOR_RGBA[:3]) * 255
    assert (np.abs(seen[0][0].astype(float) - pink).sum(axis=-1) < 90).sum() > 5


def test_closed_loop_refuses_an_unknown_condition_or_kind(capsys):
    from gaze_intent_experiments.imitation.closed_loop import main

    assert main(["--conditions", "train,banana", "--trials", "1"]) == 2
    assert "unknown condition 'banana' (of train, distractor, removed)" in capsys.readouterr().err
    assert main(["--kinds", "gaze_policy,oracle", "--trials", "1"]) == 2
    assert "unknown kind 'oracle'" in capsys.readouterr().err


@pytest.mark.slow
def test_mode_learned_runs_in_the_session_loop_with_model_files(tmp_path):
    """closed_loop's run_session with mode learned: the policy's model files (untrained, seeded)
    load from <models>/imitation, every rendered view gives the arbitration a target, and the
    trial is scored like the other modes'."""
    from gaze_intent_core.imitation import modelfile
    from gaze_intent_core.imitation.mdn import GazeMDN, NetConfig
    from gaze_intent_core.imitation.policy import GazePolicy, PolicyConfig
    from gaze_intent_experiments import closed_loop as cl
    from gaze_intent_experiments.imitation import assist

    torch.manual_seed(0)
    (tmp_path / "imitation").mkdir()
    modelfile.save(str(tmp_path / "imitation" / "gaze_mdn.npz"), GazeMDN(NetConfig()))
    modelfile.save(str(tmp_path / "imitation" / "gaze_policy_s0.npz"),
                   GazePolicy(PolicyConfig(action="keypose", head="grid")))
    made = []
    real = assist.learned_mode

    def spy(*a, **kw):
        made.append(real(*a, **kw))
        return made[-1]

    cl.learned_mode = spy
    try:
        design = cl.Design(["op1"], ["lined_up"], ["learned"], trials=1, paired=True)
        (job,) = design.sessions(["learned"], cl.Assistance(str(tmp_path)))
        res = cl.run_session(job)
    finally:
        cl.learned_mode = real
    (arb, target), = made
    assert res["job"][2] == "learned" and len(res["trials"]) == 1
    assert res["trials"][0]["mode"] == "learned"
    assert target.targets > 20 and arb.target is not None
