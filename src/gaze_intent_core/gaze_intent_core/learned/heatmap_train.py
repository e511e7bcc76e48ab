"""Training and scoring of the heat map on windows of the extracted rows (ROS-free).

A `WindowSet` holds the rows of some bags (`heatmap_data.BagFeatures.X`) and
the (bag, row, goal, phase) of every sample that is trained or scored; a
window is the HISTORY rows ending at that row, sliced on demand (rows before
the bag's first are the first row repeated, as `inputs.InputState.window`
pads), so no window is ever stored and a set costs its rows only.

Determinism: the seed sets torch's generator (initial weights) and a numpy
generator (the sampling order); torch runs single-threaded in training here
(`torch.set_num_threads(1)` by the caller) and the ops used have
deterministic CPU kernels, so the same seed gives the same weights.
"""
import time
from dataclasses import dataclass
from typing import Any, Callable, List, Optional, Sequence, Tuple

import numpy as np
from numpy.typing import ArrayLike
import torch

from .heatmap import HeatmapModel, gaussian_labels, kl_divergence, loss_fn, peak_error_cells
from .inputs import HISTORY


@dataclass
class WindowSet:
    rows: list                  # per bag (T_b, n_features) float32
    bag: np.ndarray             # (N,) int index into rows
    row: np.ndarray             # (N,) int
    goal: np.ndarray            # (N, 2) metres
    phase: np.ndarray           # (N,) int: which phase (for per-phase curves), -1 none
    action: np.ndarray          # (N,) 0 pick, 1 place
    progress: np.ndarray        # (N,) position in the phase in [0, 1)

    def __len__(self):
        return len(self.row)

    def windows(self, idx: ArrayLike, history: int = HISTORY) -> np.ndarray:
        """(len(idx), history, n_features) float32 windows of samples `idx`."""
        idx = np.asarray(idx)
        out = np.empty((len(idx), history, self.rows[0].shape[1]), dtype=np.float32)
        offs = np.arange(-history + 1, 1)
        for b in np.unique(self.bag[idx]):
            sel = np.flatnonzero(self.bag[idx] == b)
            r = np.clip(self.row[idx[sel], None] + offs[None], 0, None)
            out[sel] = self.rows[b][r]
        return out


def window_set(bag_features: Sequence[Any], keep: Callable[[Any], bool], stride: int = 1,
               offset: int = 0) -> WindowSet:
    """The samples of the phases of trials `keep(trial)` accepts, every `stride`-th row from
    `offset`."""
    rows, bags, rr, goals, phases, actions, prog = [], [], [], [], [], [], []
    n_phase = 0
    for bf in bag_features:
        b = len(rows)
        rows.append(bf.X)
        for tr in bf.trials:
            if not keep(tr):
                continue
            for action, _label, i0, i1 in tr.phases:
                r = np.arange(i0 + offset % max(stride, 1), i1, stride)
                if len(r) == 0:
                    continue
                bags.append(np.full(len(r), b))
                rr.append(r)
                goals.append(np.tile(tr.goal(action), (len(r), 1)))
                phases.append(np.full(len(r), n_phase))
                actions.append(np.full(len(r), 0 if action == "pick" else 1))
                prog.append((r - i0) / max(i1 - i0, 1))
                n_phase += 1
    cat = (lambda xs, shape=(0,): np.concatenate(xs) if xs else np.zeros(shape))  # noqa: E731
    return WindowSet(rows, cat(bags).astype(int), cat(rr).astype(int), cat(goals, (0, 2)),
                     cat(phases).astype(int), cat(actions).astype(int), cat(prog))


def train(model: HeatmapModel, data: WindowSet, epochs: int = 8, batch: int = 128,
          lr: float = 2e-3, loss: str = "mse", samples_per_epoch: Optional[int] = None,
          log: Optional[Callable[[str], None]] = None) -> List[float]:
    """Adam on `data` for `epochs`; returns the mean training loss per epoch. `samples_per_epoch`
    (default all) are drawn without replacement each epoch from the seeded generator."""
    rng = np.random.default_rng(model.seed)
    opt = torch.optim.Adam(model.net.parameters(), lr=lr)
    n = len(data) if samples_per_epoch is None else min(int(samples_per_epoch), len(data))
    history = []
    t0 = time.monotonic()
    for ep in range(int(epochs)):
        model.net.train()
        order = rng.permutation(len(data))[:n]
        total, count = 0.0, 0
        for i in range(0, n, batch):
            idx = order[i:i + batch]
            x = model.select(data.windows(idx, model.history))
            y = torch.from_numpy(gaussian_labels(data.goal[idx]))
            opt.zero_grad()
            value = loss_fn(model.net(x), y, loss)
            value.backward()
            opt.step()
            total += float(value.detach()) * len(idx)
            count += len(idx)
        history.append(total / max(count, 1))
        if log:
            log("  %s epoch %d/%d  loss %.4f  (%.0f s)"
                % (model.model_id, ep + 1, epochs, history[-1], time.monotonic() - t0))
    model.net.eval()
    return history


def score(model: HeatmapModel, data: WindowSet,
          batch: int = 4096) -> Tuple[np.ndarray, np.ndarray]:
    """Per sample: peak distance error in cells, KL(label || prediction); and the heat maps'
    peaks."""
    err, kl = np.empty(len(data)), np.empty(len(data))
    for i in range(0, len(data), batch):
        idx = np.arange(i, min(i + batch, len(data)))
        hm = model.predict(data.windows(idx, model.history))
        err[idx] = peak_error_cells(hm, data.goal[idx])
        kl[idx] = kl_divergence(gaussian_labels(data.goal[idx]), hm)
    return err, kl
