"""The active-fixation baseline of §4.5 (Table 3).

"a fixation as a time window Δt where the same AoI had consistently the highest
likelihood", and the prediction is that AoI's intention: a_i -> pick_i,
b_j -> place_j (each object has one action, so the baseline never confuses pick
with place). The gripper R is not an intention: a fixation on it predicts nothing.

Time-based, on purpose: unlike the GHMM window (the last round(Δt x rate_hz)
valid samples, `features` docstring) the baseline's Δt is a duration in
seconds, the paper's "time window Δt" of a fixation. It does not use the GHMM
window and needs no sample rate.

Operationally, at each AoI sample at time t: the *run* is the valid samples
(invalid ones are skipped, as for the GHMMs: they neither extend nor break a
run) whose most likely AoI is the current one, back to the last valid sample
where it differed; its onset is the run's first sample's stamp. A prediction
is delivered iff that AoI has been the most likely since at least t - Δt
(onset <= t - Δt) and (t - Δt, t] holds at least one valid sample (a dropout
longer than Δt is no evidence of a fixation). A valid sample with every
likelihood 0 (gaze on no AoI) has no most likely AoI and ends a run.
"""
from typing import List, Optional, Sequence

import numpy as np

from .features import AoiLayout, pick_name, place_name


def top_aoi_names(likelihoods: np.ndarray, valid: Sequence[bool],
                  layout: AoiLayout) -> List[Optional[str]]:
    """Per sample: the intent name of the most likely AoI, "R" for the gripper, None if
    none/invalid."""
    L = np.asarray(likelihoods, dtype=float)
    cols = list(layout.pick) + list(layout.place) + [layout.effector]
    names = [pick_name(i) for i in range(layout.n_pick)] + \
            [place_name(j) for j in range(layout.n_place)] + ["R"]
    sub = L[:, cols]
    arg = np.argmax(sub, axis=1)
    top = sub[np.arange(len(sub)), arg]
    out = []
    for k in range(len(sub)):
        out.append(names[arg[k]] if valid[k] and top[k] > 0 else None)
    return out


def fixation_predictions(t: Sequence[float], likelihoods: np.ndarray, valid: Sequence[bool],
                         layout: AoiLayout, window_s: float) -> List[Optional[str]]:
    """Per sample the predicted intent name or None (the Table 3 baseline)."""
    t = np.asarray(t, dtype=float)
    top = top_aoi_names(likelihoods, valid, layout)
    preds = []
    cur, onset, last_valid = None, None, -np.inf   # the current run: its AoI and onset time
    for k in range(len(t)):
        if valid[k]:
            last_valid = t[k]
            if top[k] is None or top[k] != cur:
                cur, onset = top[k], t[k]
        # invalid samples are skipped: they neither extend nor break the run
        ok = (cur is not None and cur != "R" and onset <= t[k] - window_s
              and last_valid > t[k] - window_s)
        preds.append(cur if ok else None)
    return preds
