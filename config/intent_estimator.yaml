# Node `intent_estimator` (gaze_intent_nodes): GHMM intention estimates from /gaze/aoi (paper §4).
# Models come from `make train BAGS=... MODELS=models` (python -m gaze_intent_nodes.intent.train).
/**:
  ros__parameters:
    use_sim_time: true
    model_kind: "semantic"            # naive (n = m = 3 only) | semantic (any number of objects)
    model_file: "models/semantic.npz" # must hold a model of model_kind (refused at start-up otherwise)
    window_s: 0.9                     # Δt, seconds (§4.2: best lined-up 0.9, triangle 1.3)
    kappa: 0.0                        # log-likelihood threshold κ (§4.1)
