"""The progress helper: plain lines in a log, a tqdm bar in a terminal."""
import io

import pytest

from gaze_intent_experiments.progress import Progress


class _Clock:
    def __init__(self):
        self.t = 0.0

    def __call__(self):
        return self.t


class _Tty(io.StringIO):
    def isatty(self):
        return True


def test_plain_lines_with_eta_when_not_a_terminal():
    out, clock = io.StringIO(), _Clock()
    with Progress(4, "dataset smoke", unit="trial", stream=out, clock=clock) as bar:
        clock.t = 10.0
        bar.update(1, "op1_lined_up")
        clock.t = 70.0
        bar.update(2)
        clock.t = 90.0
        bar.update(1)
    lines = out.getvalue().splitlines()
    assert lines == ["dataset smoke: 1/4 trial (25 %), 0:10 elapsed, ETA 0:30: op1_lined_up",
                     "dataset smoke: 3/4 trial (75 %), 1:10 elapsed, ETA 0:23",
                     "dataset smoke: 4/4 trial (100 %), 1:30 elapsed, ETA -"]
    assert "\r" not in out.getvalue()


def test_min_step_thins_the_lines_but_keeps_the_last():
    out = io.StringIO()
    bar = Progress(100, "train", stream=out, min_step=0.25, clock=_Clock())
    for _ in range(100):
        bar.update()
    done = [int(s.split()[1].split("/")[0]) for s in out.getvalue().splitlines()]
    assert done == [1, 26, 51, 76, 100]


def test_a_terminal_gets_a_tqdm_bar():
    out = _Tty()
    with Progress(3, "eval", unit="model", stream=out) as bar:
        for k in range(3):
            bar.update(1, "m%d" % k)
        bar.write("a line beside the bar")
    text = out.getvalue()
    assert "\r" in text and "3/3" in text and "eval" in text and "m2" in text
    assert "a line beside the bar" in text
    assert "ETA" not in text          # tqdm's own format, not the plain lines


def test_a_pty_without_a_window_size_still_shows_the_bar(monkeypatch):
    import os
    import pty
    import select

    master, slave = pty.openpty()                 # a new pty reports 0 x 0, as under `script`
    try:
        with os.fdopen(slave, "w", closefd=False) as out:
            monkeypatch.setattr("sys.stderr", out)   # tqdm sizes only its stderr / stdout
            with Progress(3, "dataset", unit="trial") as bar:
                for _ in range(3):
                    bar.update(1)
        chunks = []
        while select.select([master], [], [], 0.5)[0]:   # everything written is readable already
            chunks.append(os.read(master, 65536))
        text = b"".join(chunks).decode(errors="replace")
    finally:
        os.close(master)
        os.close(slave)
    assert "dataset: 100%" in text and "3/3" in text


def _square(x):
    return x * x


@pytest.mark.parametrize("jobs", [1, 2])
def test_run_jobs_keeps_the_items_order_and_counts_each(jobs, capsys):
    """intent.dataset.run_jobs, the one job loop of intent.train and intent.train_heatmap."""
    from gaze_intent_experiments.intent.dataset import run_jobs

    got = run_jobs(_square, [3, 1, 2, 5], jobs, "squares", unit="item", note=lambda r: "got %d" % r)
    assert got == [9, 1, 4, 25]
    lines = [ln for ln in capsys.readouterr().err.splitlines() if ln.startswith("squares:")]
    assert len(lines) == 4 and lines[-1].startswith("squares: 4/4 item")
    assert sorted(ln.rsplit(": ", 1)[1] for ln in lines) == ["got 1", "got 25", "got 4", "got 9"]
    assert run_jobs(_square, [], jobs) == []
