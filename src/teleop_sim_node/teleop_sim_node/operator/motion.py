"""Kinematic primitives of the hand: minimum-jerk sub-movements, Fitts' law
durations and tremor/sway as functions of time (so that the hand does not depend
on how often it is sampled).

- Minimum jerk (Flash & Hogan 1985): s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5, a
  bell-shaped speed profile with zero velocity and acceleration at both ends.
- Paths of natural reaches bow slightly; the bow is 16 tau^2 (1 - tau)^2 times
  a lateral vector, which keeps the endpoints' velocity at zero.
- Fitts' law (Fitts 1954): MT = a + b log2(2 D / W).
- Physiological tremor 8-12 Hz and postural sway 0.2-1 Hz (Elble 1986) as sums
  of sinusoids with random phases drawn once.
"""
import math

import numpy as np


def min_jerk(tau):
    tau = min(1.0, max(0.0, tau))
    return tau * tau * tau * (10.0 + tau * (-15.0 + 6.0 * tau))


def fitts_duration(distance, a, b, width):
    return a + b * math.log2(max(1.0, 2.0 * distance / width))


class Segment:
    """One minimum-jerk sub-movement from p0 (at t0) to p1 (at t0 + duration)."""

    __slots__ = ("t0", "duration", "p0", "p1", "bow")

    def __init__(self, t0, duration, p0, p1, bow=None):
        self.t0 = float(t0)
        self.duration = max(1e-3, float(duration))
        self.p0 = np.asarray(p0, float).copy()
        self.p1 = np.asarray(p1, float).copy()
        self.bow = np.zeros(3) if bow is None else np.asarray(bow, float)

    @property
    def t1(self):
        return self.t0 + self.duration

    def position(self, t):
        tau = (t - self.t0) / self.duration
        tau = min(1.0, max(0.0, tau))
        s = min_jerk(tau)
        bump = 16.0 * tau * tau * (1 - tau) * (1 - tau)
        return self.p0 + (self.p1 - self.p0) * s + self.bow * bump

    def done(self, t):
        return t >= self.t1


class Oscillator:
    """Sum of sinusoids per axis: amplitude * sum_k sin(2 pi f_k t + phi_k) / sqrt(K)."""

    def __init__(self, rng, amplitude, f_lo, f_hi, n=3, dims=3):
        self.amplitude = float(amplitude)
        self.f = rng.uniform(f_lo, f_hi, (n, dims))
        self.phi = rng.uniform(0.0, 2 * math.pi, (n, dims))
        self.norm = 1.0 / math.sqrt(n)

    def __call__(self, t):
        if self.amplitude == 0.0:
            return np.zeros(self.f.shape[1])
        return self.amplitude * self.norm * np.sin(2 * math.pi * self.f * t + self.phi).sum(axis=0)


def rotvec_to_quat(v):
    th = float(np.linalg.norm(v))
    if th < 1e-12:
        return np.array([0.0, 0.0, 0.0, 1.0])
    a = np.asarray(v, float) / th
    s = math.sin(th / 2)
    return np.array([a[0] * s, a[1] * s, a[2] * s, math.cos(th / 2)])
