"""Eye-tracker device model (aoi/device.py): error, statuses, latency, determinism."""
import math

import numpy as np
import pytest

from gaze_intent_core.device import tracker as device
from gaze_intent_core.device.tracker import EyeInput, EyeTrackerConfig, EyeTrackerModel

FWD = (1.0, 0.0, 0.0)


def run(cfg, n=3000, eye=lambda t: EyeInput(t, FWD), seed=1):
    m = EyeTrackerModel(cfg, seed)
    out = []
    for i in range(n):
        t = i / cfg.rate_hz
        out += m.step(t, eye(t))
    return out


def angle_deg(a, b):
    return math.degrees(math.acos(min(1.0, float(np.dot(a, b)))))


def test_accuracy_offset_and_precision_rms_sample_to_sample():
    cfg = EyeTrackerConfig(drift_deg=0.0, dropout_rate_hz=0.0, min_confidence=0.0)
    s = run(cfg)
    d = np.array([x.direction for x in s])
    assert all(x.valid for x in s)
    err = np.array([angle_deg(v, FWD) for v in d])
    assert err.mean() == pytest.approx(0.6, abs=0.02)
    s2s = np.degrees(np.arccos(np.clip(np.einsum("ij,ij->i", d[1:], d[:-1]), -1, 1)))
    assert math.sqrt(np.mean(s2s ** 2)) == pytest.approx(0.08, rel=0.1)


def test_statuses_blink_invalid_lost_and_zero_direction():
    cfg = EyeTrackerConfig(dropout_rate_hz=0.0)
    m = EyeTrackerModel(cfg, 0)
    blink = m.capture(0.00, EyeInput(0.0, FWD, eyes_open=False))
    nan = m.capture(0.01, EyeInput(0.01, (float("nan"), 0.0, 0.0)))
    zero = m.capture(0.02, EyeInput(0.02, (0.0, 0.0, 0.0)))
    stale = m.capture(1.00, EyeInput(0.5, FWD))
    none = m.capture(1.01, None)
    assert [x.status for x in (blink, nan, zero, stale, none)] == [
        device.STATUS_BLINK, device.STATUS_INVALID_INPUT, device.STATUS_INVALID_INPUT,
        device.STATUS_LOST, device.STATUS_LOST]
    for x in (blink, nan, zero, stale, none):
        assert not x.valid and x.direction == (0.0, 0.0, 0.0) and x.confidence == 0.0


def test_low_confidence_and_dropouts():
    s = run(EyeTrackerConfig(min_confidence=0.96, dropout_rate_hz=0.0), n=2000)
    low = [x for x in s if x.status == device.STATUS_LOW_CONFIDENCE]
    assert 0.2 < len(low) / len(s) < 0.8 and all(x.confidence < 0.96 for x in low)
    cfg = EyeTrackerConfig(dropout_rate_hz=2.0, dropout_mean_s=0.05)
    lost = np.mean([x.status == device.STATUS_LOST for x in run(cfg, n=6000)])
    assert lost == pytest.approx(2.0 * 0.05 / (1 + 2.0 * 0.05), abs=0.04)   # renewal: on / (on + off)


def test_latency_delays_delivery_and_keeps_capture_stamps():
    cfg = EyeTrackerConfig(latency_s=0.035)
    m = EyeTrackerModel(cfg, 0)
    delivered = {}
    for i in range(20):
        t = i * 0.01
        for x in m.step(t, EyeInput(t, FWD)):
            delivered[round(x.t, 6)] = t
    assert delivered[0.0] == pytest.approx(0.04) and delivered[0.1] == pytest.approx(0.14)


def test_same_seed_same_samples_other_seed_other_offset():
    cfg = EyeTrackerConfig()
    a, b, c = run(cfg, 300, seed=3), run(cfg, 300, seed=3), run(cfg, 300, seed=4)
    assert [x.direction for x in a] == [x.direction for x in b]
    assert [x.direction for x in a] != [x.direction for x in c]


@pytest.mark.parametrize("bad", [dict(rate_hz=0.0), dict(accuracy_deg=-1.0), dict(min_confidence=1.5),
                                 dict(latency_s=float("nan"))])
def test_bad_config_is_refused(bad):
    with pytest.raises(ValueError, match=list(bad)[0]):
        EyeTrackerModel(EyeTrackerConfig(**bad))
