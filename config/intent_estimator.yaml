# Node `intent_estimator` (gaze_intent_nodes): GHMM intention estimates from /gaze/aoi (paper §4).
# Models come from `make train BAGS=... MODELS=models` (python -m gaze_intent_experiments.intent.train).
/**:
  ros__parameters:
    use_sim_time: true
    model_kind: "semantic"            # naive (n = m = 3 only) | semantic (any number of objects) | lstm (heat map, issue 17;
                                      # model_file models/heatmap_M3.npz, kappa = its mass threshold, default 0.5)
    model_file: "models/semantic.npz" # must hold a model of model_kind (refused at start-up otherwise)
    # The window: the last W = round(window_s × rate_hz) *valid* AoI samples (W = 90 at 0.9 s, 100 Hz).
    # Invalid samples (blink, low confidence, lost) are skipped and not counted; before W valid samples
    # have arrived the window is all of them. Offline evaluation (intent.evaluate) uses the same rule.
    window_s: 0.9                     # Δt, seconds (§4.2: best lined-up 0.9, triangle 1.3)
    rate_hz: 100.0                    # eye-tracker AoI rate: must equal rate_hz in config/eye_tracker.yaml
    # kappa: log-likelihood threshold κ (§4.1). Unset: the model file's calibrated κ (metadata kappa:
    # chosen by intent.train so that the predictability on calibration data is the paper's).
    # Set it (e.g. kappa: 0.0, the paper's value on its own feature scale) to override.
    # Transport at device rates: < 0 = auto (0 below 300 Hz: one executor wake-up per sample; from 300 Hz,
    # poll the queue in the callback at 0.8 of the sample period, since a wake-up costs ~0.3 ms of CPU).
    poll_period_s: -1.0
