"""`make dataset` on local processes or on Ray: the choice, and the same bags either way."""
import os

import pytest

from gaze_intent_experiments.datagen.executor import ExecutorError, pick_executor


def test_executor_is_local_unless_ray_is_asked_for(monkeypatch):
    monkeypatch.delenv("RAY_ADDRESS", raising=False)
    assert pick_executor(None) == "local"
    assert pick_executor("ray") == "ray"
    monkeypatch.setenv("RAY_ADDRESS", "127.0.0.1:6379")
    assert pick_executor(None) == "ray"
    assert pick_executor("local") == "local"
    with pytest.raises(ExecutorError, match="executor 'dask'"):
        pick_executor("dask")


def _files(root):
    out = {}
    for d, _, names in os.walk(root):
        for n in names:
            if n != "index.json":       # it holds the wall time and the executor's name
                p = os.path.join(d, n)
                with open(p, "rb") as f:
                    out[os.path.relpath(p, root)] = f.read()
    return out


@pytest.mark.slow
def test_ray_writes_the_bags_local_processes_write(tmp_path):
    ray = pytest.importorskip("ray")
    from gaze_intent_experiments.datagen.compare import compare_datasets
    from gaze_intent_experiments.datagen.generate import generate

    spec = tmp_path / "tiny.yaml"
    spec.write_text("name: tiny\noperators: [op1, op3]\nscenes:\n  lined_up: 1\nseed: 11\nrest_s: 1.0\n")
    local = generate(str(spec), str(tmp_path / "local"), jobs=2, progress=False, executor="local")
    ray.init(num_cpus=2, include_dashboard=False)
    try:
        on_ray = generate(str(spec), str(tmp_path / "ray"), jobs=2, progress=False, executor="ray")
    finally:
        ray.shutdown()
    strip = [{k: v for k, v in s.items() if k != "wall_s"} for s in local["sessions"]]
    assert strip == [{k: v for k, v in s.items() if k != "wall_s"} for s in on_ray["sessions"]]
    assert on_ray["executor"] == "ray" and len(strip) == 2
    report = []
    assert compare_datasets(str(tmp_path / "local"), str(tmp_path / "ray"), tol=0.0, out=report.append) == 0, report
    a, b = _files(tmp_path / "local"), _files(tmp_path / "ray")
    assert sorted(a) == sorted(b) and len(a) >= 4
    assert [k for k in a if a[k] != b[k]] == []
