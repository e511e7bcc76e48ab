# Training protocol of the intent GHMMs (Fuchs & Belardinelli 2021, §4.1, §4.3).
# Read by `python -m gaze_intent_nodes.intent.train` and `...intent.evaluate`;
# every key can be overridden on their command lines.
training_operators: [op1, op2]   # config/operators/<name>.yaml; the others are the unseen operators
train_configuration: lined_up    # the paper trains on lined-up data only
train_fraction: 0.7              # share of the training operators' clean lined-up trials used for training;
                                 # the rest are their "unseen sequences" in the test set (paper: 160 train / 128 test)
n_states: {naive: 5, semantic: 4}
restarts: 5                      # random initialisations per GHMM; the best training log-likelihood is kept
n_iter: 100                      # Baum-Welch iterations (at most)
tol: 0.01                        # stop when the log-likelihood gains less than this (nats)
min_covar: 0.001                 # variance floor; features are likelihoods in [0, 1]
seed: 2021
window_s: 0.9                    # stored in the model file: the live estimator's default Δt (§4.2)
rate_hz: null                    # evaluation: the AoI rate of the bags; the window is the last
                                 # round(Δt × rate_hz) valid samples. null = rate_hz of config/eye_tracker.yaml
kappa: 0.0                       # §4.1
