# The paper-size dataset (Fuchs & Belardinelli 2021, §4.1): both configurations,
# four operators, targets drawn per trial (balanced over the 3 x 3 pick/place pairs).
# The split (config/training.yaml `split`) takes clean trials only (successful, one
# grasp attempt, no failure): per training operator 40 lined-up for training
# (160 sequences in all) and 8 lined-up + 20 triangle for the test; op3 / op4 give
# 24 lined-up + 19 triangle test trials each (test: 128 lined-up and 156 triangle
# sequences, as the paper). The training operators' other clean trials are the
# calibration set of κ. Trials per session below = those needs divided by each
# operator's clean rate, plus a margin of about 2 binomial standard deviations.
# Measured on this spec (388 trials, 300 clean; tests/data/paper_clean_pattern.json):
# clean lined-up op1 58/75, op2 69/85, op3 31/48, op4 35/50; triangle 30/34, 30/36,
# 23/30, 24/30: the split's counts are met, with 10 + 21 lined-up and 10 + 10 triangle
# calibration trials left for op1 + op2.
name: paper
operators: [op1, op2, op3, op4]      # config/operators/<name>.yaml
scenes:                              # config/scenes/<name>.yaml: trials per operator
  lined_up: {op1: 75, op2: 85, op3: 48, op4: 50}
  triangle: {op1: 34, op2: 36, op3: 30, op4: 30}
seed: 2021                           # every trial's seed derives from this, the operator and the scene
rest_s: 1.0                          # rest between trials in generated data (the live graph uses 5 s)
