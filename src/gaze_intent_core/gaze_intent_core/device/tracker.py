"""What an eye tracker adds to where the eyes point (ROS-free, explicit time, seeded).

The paper's device is a Pupil Core, binocular, 100 Hz, 0.6 deg accuracy (§3.1).
Seed 001 quotes Pupil's 0.6 deg accuracy
with 0.08 deg precision (Kassner et al. 2014). The model, per sample at the
tracker rate:

- accuracy: a calibration offset, constant per session, of `accuracy_deg` in a
  random direction, plus a slow drift (Ornstein-Uhlenbeck, `drift_deg` RMS,
  `drift_tau_s`), e.g. from headset slippage;
- precision: independent Gaussian noise per sample. `precision_deg` is the RMS
  sample-to-sample angle (the usual definition, Holmqvist et al. 2012); for
  i.i.d. isotropic noise that is 2 sigma per axis, so sigma = precision / 2;
- confidence: Pupil's pupil-detection confidence in [0, 1], high while tracking;
  a sample below `min_confidence` (Pupil's default 0.6) is STATUS_LOW_CONFIDENCE;
- dropouts: short tracking losses (STATUS_LOST), starting as a Poisson process
  (`dropout_rate_hz`), lasting an exponential time (`dropout_mean_s`); a stale or
  missing eye stream is also LOST;
- blinks: the operator's eyes_open = false is STATUS_BLINK (confidence 0);
- latency: a sample captured at t is delivered `latency_s` later (stamped with t).

An invalid sample has direction (0, 0, 0), never a stale or fabricated direction.
"""
import math
from collections import deque
from dataclasses import dataclass
from typing import List, Optional

import numpy as np

STATUS_VALID = 0
STATUS_BLINK = 1
STATUS_LOW_CONFIDENCE = 2
STATUS_LOST = 3
STATUS_INVALID_INPUT = 4
STATUS_NAMES = {STATUS_VALID: "valid", STATUS_BLINK: "blink",
                STATUS_LOW_CONFIDENCE: "low confidence",
                STATUS_LOST: "lost", STATUS_INVALID_INPUT: "invalid input"}


@dataclass
class EyeTrackerConfig:
    rate_hz: float = 100.0          # Pupil Core as in the paper
    accuracy_deg: float = 0.6       # mean angular offset after calibration
    drift_deg: float = 0.1          # RMS of the slow drift on top of the offset
    drift_tau_s: float = 60.0
    precision_deg: float = 0.08     # RMS sample-to-sample (seed 001, Kassner et al. 2014)
    min_confidence: float = 0.6     # Pupil Capture's default threshold
    dropout_rate_hz: float = 0.05   # tracking losses per second
    dropout_mean_s: float = 0.05
    latency_s: float = 0.0
    eye_timeout_s: float = 0.1      # an eye stream older than this is a lost track

    def validate(self) -> "EyeTrackerConfig":
        for name in ("rate_hz", "drift_tau_s", "dropout_mean_s", "eye_timeout_s"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ValueError("eye tracker %s must be finite and > 0, got %r" % (name, v))
        for name in ("accuracy_deg", "drift_deg", "precision_deg", "dropout_rate_hz", "latency_s"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise ValueError("eye tracker %s must be finite and >= 0, got %r" % (name, v))
        if not 0.0 <= self.min_confidence <= 1.0:
            raise ValueError("eye tracker min_confidence must be in [0, 1], got %r"
                             % self.min_confidence)
        return self


@dataclass
class EyeInput:
    """The operator's eyes at time `t` (OperatorEye): viewer-frame direction, lids."""

    t: float
    direction: tuple
    eyes_open: bool = True


@dataclass
class GazeSampleData:
    t: float                        # capture time (the stamp)
    direction: tuple                # unit, viewer frame; (0, 0, 0) unless valid
    azimuth: float                  # rad; 0 unless valid
    elevation: float
    confidence: float
    status: int

    @property
    def valid(self) -> bool:
        return self.status == STATUS_VALID


def _rotate_small(d, dh, dv):
    """Turn unit direction d by (dh, dv) radians along its azimuth / elevation tangents."""
    az = math.atan2(d[1], d[0])
    el = math.atan2(d[2], math.hypot(d[0], d[1]))
    e_az = np.array([-math.sin(az), math.cos(az), 0.0])
    e_el = np.array([-math.sin(el) * math.cos(az), -math.sin(el) * math.sin(az), math.cos(el)])
    th = math.hypot(dh, dv)
    if th < 1e-15:
        return d
    u = (dh * e_az + dv * e_el) / th
    out = math.cos(th) * d + math.sin(th) * u
    return out / np.linalg.norm(out)


class EyeTrackerModel:
    """Sampling, error and delivery of a simulated eye tracker.

    `step(t, eye)` captures one sample at time t from the latest eye state (or None)
    and returns the samples due for delivery at t (latency). Deterministic given
    the seed and the sequence of calls.
    """

    def __init__(self, config: Optional[EyeTrackerConfig] = None, seed: int = 0):
        self.cfg = (config or EyeTrackerConfig()).validate()
        self.rng = np.random.default_rng(seed)
        a = self.rng.uniform(0.0, 2.0 * math.pi)
        self.offset = math.radians(self.cfg.accuracy_deg) * np.array([math.cos(a), math.sin(a)])
        self.drift = self.rng.normal(0.0, math.radians(self.cfg.drift_deg), 2)
        self._last_t = None
        self._dropout_until = -math.inf
        self._queue = deque()

    def _advance(self, t):
        dt = 0.0 if self._last_t is None else max(t - self._last_t, 0.0)
        self._last_t = t
        if dt > 0.0:
            rho = math.exp(-dt / self.cfg.drift_tau_s)        # exact OU step
            self.drift = rho * self.drift + math.sqrt(1 - rho * rho) * self.rng.normal(
                0.0, math.radians(self.cfg.drift_deg), 2)
            if self.rng.random() < -math.expm1(-self.cfg.dropout_rate_hz * dt):
                self._dropout_until = t + self.rng.exponential(self.cfg.dropout_mean_s)

    def capture(self, t: float, eye: Optional[EyeInput]) -> GazeSampleData:
        """The sample the tracker records at time t."""
        self._advance(t)
        cfg = self.cfg
        # drawn every sample whatever the outcome, so one seed gives one noise sequence
        noise = self.rng.normal(0.0, math.radians(cfg.precision_deg) / 2.0, 2)
        conf = float(self.rng.beta(30.0, 1.5))               # mean 0.95, rarely below 0.8

        def bad(status, c=0.0):
            return GazeSampleData(t, (0.0, 0.0, 0.0), 0.0, 0.0, c, status)

        if eye is None or t - eye.t > cfg.eye_timeout_s or t < self._dropout_until:
            return bad(STATUS_LOST)
        d = np.asarray(eye.direction, float)
        n = float(np.linalg.norm(d)) if d.shape == (3,) else float("nan")
        if not math.isfinite(n) or n < 1e-9:
            return bad(STATUS_INVALID_INPUT)
        if not eye.eyes_open:
            return bad(STATUS_BLINK)
        if conf < cfg.min_confidence:
            return bad(STATUS_LOW_CONFIDENCE, conf)
        err = self.offset + self.drift + noise
        g = _rotate_small(d / n, err[0], err[1])
        return GazeSampleData(t, tuple(float(c) for c in g), math.atan2(g[1], g[0]),
                              math.atan2(g[2], math.hypot(g[0], g[1])), conf, STATUS_VALID)

    def step(self, t: float, eye: Optional[EyeInput]) -> List[GazeSampleData]:
        """Capture at t; return every sample whose delivery time (capture + latency) has come."""
        self._queue.append(self.capture(t, eye))
        out = []
        while self._queue and self._queue[0].t + self.cfg.latency_s <= t + 1e-9:
            out.append(self._queue.popleft())
        return out
