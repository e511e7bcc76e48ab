"""Gaussian HMMs for gaze-based intent estimation, numpy only (no ROS).

Fuchs & Belardinelli (2021) train one Gaussian HMM per intention (naive
model: 6 HMMs x 5 states on 7 AoI likelihoods + the grasp button, section
4.1; semantic model: 2 HMMs x 4 states on 5 arranged features, section 4.3)
and score the last window of gaze samples under all of them at every sample.

* :class:`GaussianHMM` -- hmmlearn's API and EM estimator, robust to the
  degenerate features of this data (gaussian_hmm.py).
* :class:`SlidingWindowScorer` -- the window log-likelihood of every model at
  every new sample, in a fixed number of numpy calls; :func:`score_windows`,
  the same for recorded sequences (streaming.py).
* :class:`ModelBank`, ``GaussianHMM.save/load`` -- the model file format
  (io.py).
"""

from .gaussian_hmm import ConvergenceMonitor, GaussianHMM, NotFittedError
from .io import ModelBank, ModelFileError
from .streaming import SlidingWindowScorer, score_windows

__all__ = ["ConvergenceMonitor", "GaussianHMM", "ModelBank", "ModelFileError", "NotFittedError",
           "SlidingWindowScorer", "score_windows"]
