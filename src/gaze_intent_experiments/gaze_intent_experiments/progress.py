"""Progress of a long command: a tqdm bar with an ETA in a terminal, plain lines in a log.

    with Progress(total=388, desc="dataset", unit="trial") as bar:
        for res in results:
            bar.update(res["trials"], "op1_lined_up 75 trials")

When the stream (stderr by default) is a terminal, a tqdm bar shows the count, the rate
and the ETA, with the last note beside it. Otherwise (CI logs, a pipe, a file) every
update is one self-contained line, `desc: done/total unit (pct %), elapsed, ETA: note`,
because a bar's carriage returns make a log unreadable; `min_step` thins those lines
for commands with many small steps.
"""
import os
import sys
import time
from typing import Optional, TextIO


def _clock(s: float) -> str:
    s = int(round(s))
    if s >= 3600:
        return "%d:%02d:%02d" % (s // 3600, s // 60 % 60, s % 60)
    return "%d:%02d" % (s // 60, s % 60)


def _columns(stream) -> int:
    try:
        return os.get_terminal_size(stream.fileno()).columns
    except (AttributeError, OSError, ValueError):
        return 0


class Progress:
    """A progress display over `total` units of work (module docstring)."""

    def __init__(self, total: int, desc: str, unit: str = "it", stream: Optional[TextIO] = None,
                 tty: Optional[bool] = None, min_step: float = 0.0, clock=time.monotonic):
        """`tty` None: a bar exactly when `stream` is a terminal. `min_step`: in plain mode, the
        fraction of `total` (0..1) to advance before another line is written (the last
        update always writes one)."""
        self.total, self.desc, self.unit = int(total), desc, unit
        self.stream = sys.stderr if stream is None else stream
        if tty is None:
            isatty = getattr(self.stream, "isatty", None)
            tty = bool(isatty and isatty())
        self.done, self.min_step, self._clock = 0, float(min_step), clock
        self._t0 = clock()
        self._last_line = None          # units done at the last plain line
        self._bar = None
        if tty:
            from tqdm import tqdm
            # a pty without a window size reports 0 x 0, where tqdm would hide the bar
            sized = _columns(self.stream) > 0
            self._bar = tqdm(total=self.total, desc=desc, unit=unit, file=self.stream,
                             dynamic_ncols=sized, ncols=None if sized else 80,
                             nrows=None if sized else 24)

    def update(self, n: int = 1, note: str = "") -> None:
        """Count `n` more units done; `note` says what just finished."""
        self.done += int(n)
        if self._bar is not None:
            if note:
                self._bar.set_postfix_str(note, refresh=False)
            self._bar.update(int(n))
            return
        last = self.done >= self.total
        if (not last and self._last_line is not None
                and self.done - self._last_line < self.min_step * self.total):
            return
        self._last_line = self.done
        self.stream.write(self.line(note) + "\n")
        self.stream.flush()

    def line(self, note: str = "") -> str:
        """The plain line of the current state."""
        el = self._clock() - self._t0
        pct = 100.0 * self.done / self.total if self.total else 100.0
        eta = "-"
        if 0 < self.done < self.total:
            eta = _clock(el * (self.total - self.done) / self.done)
        return "%s: %d/%d %s (%.0f %%), %s elapsed, ETA %s%s" % (
            self.desc, self.done, self.total, self.unit, pct, _clock(el), eta,
            ": " + note if note else "")

    def write(self, text: str) -> None:
        """A line of output that does not break the bar."""
        if self._bar is not None:
            self._bar.write(text, file=self.stream)
        else:
            self.stream.write(text + "\n")
            self.stream.flush()

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()
            self._bar = None

    def __enter__(self) -> "Progress":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
