# Five times the paper-size dataset (config/datasets/paper.yaml), for the learned estimators
# (issue 17): the same four operators and two configurations, every session's trial count
# times five (1940 trials against the paper's 388; the thesis had 1476 episodes), a new seed
# so that no trial repeats one of the paper set. One bag per (operator, scene), as every spec.
# Generation time on this machine: see bench/results/dataset_executors.json and the README.
name: large
operators: [op1, op2, op3, op4]      # config/operators/<name>.yaml
scenes:                              # config/scenes/<name>.yaml: trials per operator
  lined_up: {op1: 375, op2: 425, op3: 240, op4: 250}
  triangle: {op1: 170, op2: 180, op3: 150, op4: 150}
seed: 2027                           # every trial's seed derives from this, the operator and the scene
rest_s: 1.0                          # rest between trials in generated data (the live graph uses 5 s)
