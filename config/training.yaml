# Training protocol of the intent GHMMs (Fuchs & Belardinelli 2021, §4.1, §4.3).
# Read by `python -m gaze_intent_experiments.intent.train` and `...intent.evaluate`;
# every key can be overridden on their command lines.
training_operators: [op1, op2]   # config/operators/<name>.yaml; the others are the unseen operators
train_configuration: lined_up    # the paper trains on lined-up data only
split:                           # the paper's sizes (§4.1), clean trials only, in recording order
                                 # (dataset.split_trials); a trial gives a pick and a place sequence
  train_trials: 40               # per training operator, lined-up: 2 x 40 trials = 160 sequences
  test_trials:                   # per configuration and operator, after the training trials
    lined_up: {op1: 8, op2: 8, op3: 24, op4: 24}     # 64 trials = 128 sequences (paper: 128)
    triangle: {op1: 20, op2: 20, op3: 19, op4: 19}   # 78 trials = 156 sequences (paper: 156)
  # every other clean trial of the training operators is their configuration's
  # calibration set: κ is chosen on it (below), never on the test set
n_states: {naive: 5, semantic: 4}
restarts: 5                      # random initialisations per GHMM; the best training log-likelihood is kept
n_iter: 100                      # Baum-Welch iterations (at most)
tol: 0.01                        # stop when the log-likelihood gains less than this (nats)
min_covar: 0.001                 # variance floor; features are likelihoods in [0, 1]
seed: 2021
window_s: 0.9                    # stored in the model file: the live estimator's default Δt (§4.2)
rate_hz: null                    # evaluation: the AoI rate of the bags; the window is the last
                                 # round(Δt × rate_hz) valid samples. null = rate_hz of config/eye_tracker.yaml
kappa: 0.0                       # §4.1: the paper's κ, the second table of the evaluation
kappa_calibration: paper         # κ per model and configuration such that the calibration set's
                                 # predictability is the paper's (Table 2) at the configuration's Δt;
                                 # stored in each model file, used by the estimator unless kappa is given
