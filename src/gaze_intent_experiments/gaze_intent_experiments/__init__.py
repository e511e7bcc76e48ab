"""Offline drivers: data generation, dataset reading, training, evaluation, reports, closed loop,
operator calibration, the gaze-following experiment."""
