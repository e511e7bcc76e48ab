"""Bayesian fusion of gaze and hand (seed 003's MAP estimate, applied to gaze + hand).

For the candidates g of a scene (pick_i = cylinder i, place_j = place disk j):

    log P(g | gaze, hand) = log P(g) + w_gaze G_g + w_aoi V_g + w_prog R_g - w_dist D_g - w_act A_g
                            + w_1s M1_g + w_2s M2_g + const

- P(g): the prior (`prior.OperatorPrior`; uniform without one).
- G_g: the gaze likelihood, the GHMM window log-likelihood of g per valid
  sample of the window (log p(window | g) / N, `intent.decision`'s scale).
  w_gaze is then the number of independent samples the window is worth.
  Per sample it is floored at -GAZE_FLOOR below the best goal: the GHMMs'
  densities are narrow (variance floor 1e-3), so one sample can put a goal
  hundreds of nats down, and a linear weight would then have to be tiny to
  survive the few windows where that goal is the true one.
- V_g: the AoI likelihood of g itself, log(AOI_EPS + the mean of g's AoI
  likelihood over the last `aoi_window_s` of valid samples): the gaze on the
  goal now, which the GHMM's longer window answers only later.
- M1_g, M2_g: the same AoI term over the last 1 s and 2 s of valid samples
  (AOI_MEMORY_S): where the operator has looked during the action. The
  operator looks at the goal, then at the gripper as it travels, so the 0.3 s
  term loses the goal again while the hand is still far from it; on op1/op2's
  calibration trials these two terms take most of the AoI weight, and on the
  unseen operators they alone lift the accuracy at 80 % predictability from
  93.1 / 90.7 % to 94.7 / 91.1 % (lined-up / triangle; reports/fusion).
- The hand likelihood, in the manner of Dragan & Srinivasa's goal-directed
  motion (P(g | xi_{S->Q}) proportional to exp(V_g(S) - V_g(Q)) with V_g the
  straight-line distance to g, the path cost being common to all goals):
  R_g = d(S, g) - d(Q, g), the hand's progress toward g in the table plane
  over the last `horizon_s` (S the hand then, Q now), metres; D_g =
  min(d(Q, g), `distance_cap_m`), how far the hand is from g now (a hand that
  stopped near a goal is there for it), capped because a hand far from every
  goal says nothing about which it will go to: uncapped, the rest pose (0.3-
  0.6 m from every cylinder) named the nearest cylinder with confidence, and
  most of the errors left at 80 % predictability were those guesses in the
  first second of a pick, before the operator had looked (reports/fusion);
  A_g = 1 when g's action disagrees with the grasp state (a place
  goal while the trigger is released, a pick goal while it is pressed).
  Without a hand position R, D are 0 for every goal.

The weights are fitted by maximum likelihood of the true intention over the
training operators' samples (`fit_weights`: a conditional logit, convex in
the weights), so the posterior is a calibrated probability on those
operators, not only an argmax; `horizon_s` and `distance_cap_m` are chosen on
the same data (the lowest fitted NLL). A
prediction is delivered when the top posterior exceeds `kappa`.

Model files: an .npz holding the weights and a JSON metadata member (format,
the GHMM file it reads the gaze likelihood from, window, horizon, κ,
training record), loaded with allow_pickle=False; a bad file is refused with
"fusion model file <path>: <field>: <problem>".
"""
import json
import os
from dataclasses import dataclass, field
from typing import Any, Optional, Sequence, Tuple

import numpy as np
from numpy.typing import ArrayLike

from .npz_file import check_format, json_member, open_npz, write_npz

FEATURES = ("gaze", "aoi", "progress", "distance", "action", "aoi_1s", "aoi_2s")
SIGNS = np.array([1.0, 1.0, 1.0, -1.0, -1.0, 1.0, 1.0])   # how each enters the log posterior
AOI_MEMORY_S = (1.0, 2.0)      # the windows of aoi_1s, aoi_2s
GAZE_FLOOR = 5.0       # nats per sample below the best goal (module docstring)
AOI_EPS = 0.01         # AoI likelihoods are in [0, 1]; a goal not looked at is not impossible
FORMAT = "gaze_intent_nodes.fusion"
FORMAT_VERSION = 2
KIND_PICKABLE = 0      # SceneObject.KIND_*
KIND_PLACE_TARGET = 1


@dataclass
class Candidates:
    """The candidate goals of a trial in intent-name order."""

    names: list
    xy: np.ndarray          # (K, 2) world frame, metres
    color: np.ndarray       # (K, 3) r g b in [0, 1]
    size: np.ndarray        # (K, 2) radius, height [m]
    action: np.ndarray      # (K,) 0 pick, 1 place

    def features(self) -> np.ndarray:
        """(K, 7) object features in prior.OBJECT_FEATURES order."""
        return np.column_stack([self.color, self.size, self.xy])


def candidates_from_scene(scene: Any, intent_names: Sequence[str]) -> Candidates:
    """From a SceneState (duck-typed): the Candidates for `intent_names` (pick_i, place_j);
    ValueError if the scene lacks one."""
    objs = {}
    for o in scene.objects:
        if int(o.kind) == KIND_PICKABLE:
            objs["pick_%d" % int(o.index)] = o
        elif int(o.kind) == KIND_PLACE_TARGET:
            objs["place_%d" % int(o.index)] = o
    missing = [n for n in intent_names if n not in objs]
    if missing:
        raise ValueError("scene of trial %s has no object for %s" % (getattr(scene, "trial_id",
                                                                             "?"), missing))
    os_ = [objs[n] for n in intent_names]
    return Candidates(
        names=list(intent_names),
        xy=np.array([[o.pose.position.x, o.pose.position.y] for o in os_], float),
        # a place disk's colour is the cue (shown on the target disk only, in the pick target's
        # colour):
        # as a feature it would hand the answer to the prior; place disks count as colourless
        color=np.array([[o.color.r, o.color.g,
                         o.color.b] if n.startswith("pick_") else [0.0, 0.0, 0.0]
                        for n, o in zip(intent_names, os_)], float),
        size=np.array([[o.dimensions[0], o.dimensions[2]] for o in os_], float),
        action=np.array([0 if n.startswith("pick_") else 1 for n in intent_names], int))


def hand_features(hand_now: ArrayLike, hand_then: ArrayLike, grasp: ArrayLike,
                  cands: Candidates, distance_cap_m: Optional[float] = None) -> np.ndarray:
    """(T, K, 3) progress, distance (capped at `distance_cap_m`, None: not), action mismatch for
    hand positions (T, 3) now and `horizon_s` before (NaN: unknown, features 0), grasp state (T,)
    0/1."""
    now = np.asarray(hand_now, float)[:, None, :2]
    then = np.asarray(hand_then, float)[:, None, :2]
    g = cands.xy[None, :, :]
    d_now = np.linalg.norm(now - g, axis=2)
    d_then = np.linalg.norm(then - g, axis=2)
    prog = np.where(np.isfinite(d_then) & np.isfinite(d_now), d_then - d_now, 0.0)
    dist = np.where(np.isfinite(d_now), d_now, 0.0)
    if distance_cap_m is not None:
        dist = np.minimum(dist, distance_cap_m)
    pressed = np.asarray(grasp, float)[:, None] >= 0.5
    act = np.where(pressed, cands.action[None, :] == 0, cands.action[None, :] == 1).astype(float)
    return np.stack([prog, dist, act], axis=2)


def gaze_features(ll: ArrayLike, n: ArrayLike) -> np.ndarray:
    """(T, K) per-sample window log-likelihoods, shifted so that each row's maximum is 0 (the
    posterior is shift-invariant per row). A goal not scored (-inf) while others were gets the
    row's
    lowest score; a row without a window (n = 0 or nothing scored) is 0 for every goal."""
    ll = np.asarray(ll, float)
    n = np.asarray(n, float).reshape(-1)
    fin = np.isfinite(ll)
    z = np.where(fin, ll, 0.0) / np.maximum(n, 1.0)[:, None]
    top = np.where(fin, z, -np.inf).max(axis=1) if ll.size else np.zeros(len(ll))
    low = np.where(fin, z, np.inf).min(axis=1) if ll.size else np.zeros(len(ll))
    has = np.isfinite(top) & (n > 0)
    z = np.where(fin, z, low[:, None]) - np.where(has, top, 0.0)[:, None]
    z[~has] = 0.0
    return np.maximum(z, -GAZE_FLOOR)


def aoi_columns(layout: Any, intent_names: Sequence[str]) -> np.ndarray:
    """The AoI likelihood column of each goal (pick_i: a_i, place_j: b_j) in the message's
    order."""
    return np.array([layout.pick[int(n[5:])] if n.startswith("pick_") else layout.place[int(n[6:])]
                     for n in intent_names], int)


def aoi_features(likelihoods: ArrayLike, valid: ArrayLike, columns: ArrayLike,
                 window: int) -> np.ndarray:
    """(T, K) log(AOI_EPS + mean AoI likelihood of each goal over the last `window` valid samples
    at
    or before each sample); log(AOI_EPS) for every goal before the first valid sample."""
    L = np.asarray(likelihoods, float)[:, columns]
    v = np.asarray(valid, bool)
    c = np.vstack([np.zeros((1, L.shape[1])), np.cumsum(np.where(v[:, None], L, 0.0), axis=0)])
    e = np.cumsum(v)                            # valid samples at or before each sample
    s = np.maximum(e - int(window), 0)
    # c over all samples: map valid-sample counts to sample positions
    pos = np.concatenate([[0], np.flatnonzero(v) + 1])
    total = c[pos[e]] - c[pos[s]]
    n = (e - s)[:, None]
    return np.log(AOI_EPS + np.where(n > 0, total / np.maximum(n, 1), 0.0))


def stack_features(gaze: ArrayLike, aoi: ArrayLike, hand: ArrayLike,
                   memory: ArrayLike) -> np.ndarray:
    """(T, K, 7) in FEATURES order, signed as they enter the log posterior: gaze, aoi (T, K),
    hand (T, K, 3), memory (T, K, 2) the AoI terms over AOI_MEMORY_S."""
    return np.concatenate([np.asarray(gaze, float)[:, :, None], np.asarray(aoi, float)[:, :, None],
                           np.asarray(hand, float), np.asarray(memory, float)],
                          axis=2) * SIGNS


def log_posterior(X: np.ndarray, weights: ArrayLike, log_prior: ArrayLike) -> np.ndarray:
    """(T, K) normalised log posterior from signed features X (T, K, F), weights (F,) and the log
    prior (K,) or (T, K)."""
    z = X @ np.asarray(weights, float) + np.asarray(log_prior, float)
    m = z.max(axis=1, keepdims=True)
    return z - m - np.log(np.sum(np.exp(z - m), axis=1, keepdims=True))


def fit_weights(X: ArrayLike, y: ArrayLike, log_prior: ArrayLike, x0: Optional[ArrayLike] = None,
                l2: float = 1e-4) -> Tuple[np.ndarray, float]:
    """Maximum-likelihood weights (F,) of the conditional logit: X (N, K, F) signed features, y
    (N,)
    true goal index, log_prior (N, K). Returns (weights, mean NLL)."""
    from scipy.optimize import minimize

    X = np.asarray(X, float)
    y = np.asarray(y, int)
    lp = np.asarray(log_prior, float)
    rows = np.arange(len(y))

    def f(w):
        logp = log_posterior(X, w, lp)
        p = np.exp(logp)
        nll = -logp[rows, y].mean() + l2 * w @ w
        grad = -(X[rows, y] - np.einsum("nk,nkf->nf", p, X)).mean(axis=0) + 2 * l2 * w
        return nll, grad

    x0 = np.ones(X.shape[2]) if x0 is None else np.asarray(x0, float)
    res = minimize(f, x0, jac=True, method="L-BFGS-B")
    return res.x, float(res.fun)


@dataclass
class FusionModel:
    """Weights and operating point of the fused estimator, and the GHMM it reads the gaze from."""

    weights: np.ndarray
    horizon_s: float
    kappa: float
    gaze_model: str                       # GHMM file name, relative to the fusion file's folder
    window_s: float
    aoi_window_s: float = 0.3
    metadata: dict = field(default_factory=dict)
    model_id: str = "fused"
    distance_cap_m: Optional[float] = None    # the distance term's cap (module docstring)

    def save(self, path: str) -> None:
        meta = dict(format=FORMAT, format_version=FORMAT_VERSION, features=list(FEATURES),
                    horizon_s=float(self.horizon_s), kappa=float(self.kappa),
                    gaze_model=self.gaze_model,
                    window_s=float(self.window_s), aoi_window_s=float(self.aoi_window_s),
                    distance_cap_m=(None if self.distance_cap_m is None
                                    else float(self.distance_cap_m)),
                    metadata=self.metadata)
        write_npz(path, {"weights": np.asarray(self.weights, float),
                         "metadata": np.array(json.dumps(meta))})

    def gaze_model_path(self, path: str) -> str:
        return os.path.join(os.path.dirname(os.path.abspath(path)), self.gaze_model)

    @classmethod
    def load(cls, path: str) -> "FusionModel":
        """Read and check a fusion model file (module docstring); ValueError naming file and
        field."""
        def fail(fld, problem):
            raise ValueError("fusion model file %s: %s: %s" % (path, fld, problem))
        with open_npz(path, "fusion model file", fail) as npz:
            if "weights" not in npz.files:
                fail("weights", "missing")
            meta = json_member(npz, "metadata", fail)
            try:
                w = np.asarray(npz["weights"], float)
            except ValueError as exc:
                fail("weights", str(exc))
        check_format(meta, FORMAT, FORMAT_VERSION, fail, FEATURES)
        if w.shape != (len(FEATURES),) or not np.isfinite(w).all():
            fail("weights", "must be %d finite numbers, got shape %s" % (len(FEATURES), w.shape))
        for key, lo in (("horizon_s", 0.0), ("window_s", 0.0), ("aoi_window_s", 0.0)):
            v = meta.get(key)
            if not isinstance(v, (int, float)) or not np.isfinite(v) or v <= lo:
                fail(key, "%r is not a number > %g" % (v, lo))
        k = meta.get("kappa")
        if not isinstance(k, (int, float)) or not 0.0 <= k < 1.0:
            fail("kappa", "%r is not a posterior threshold in [0, 1)" % (k,))
        g = meta.get("gaze_model")
        if not isinstance(g, str) or not g:
            fail("gaze_model", "%r is not a file name" % (g,))
        cap = meta.get("distance_cap_m")
        if cap is not None and (not isinstance(cap, (int, float)) or not np.isfinite(cap)
                                or cap <= 0):
            fail("distance_cap_m", "%r is neither null nor a number > 0" % (cap,))
        return cls(w, float(meta["horizon_s"]), float(k), g, float(meta["window_s"]),
                   float(meta["aoi_window_s"]),
                   dict(meta.get("metadata") or {}), model_id=os.path.basename(path),
                   distance_cap_m=None if cap is None else float(cap))
