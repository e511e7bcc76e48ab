# The paper-size dataset (Fuchs & Belardinelli 2021, §4.1): both configurations,
# four operators, targets drawn per trial (balanced over the 3 x 3 pick/place pairs).
# Paper: lined-up 180 pick + 180 place sequences, triangle 97 + 97 (554 in all).
# Here: 4 operators x (45 lined-up + 23 triangle) = 272 trials = 544 sequences.
name: paper
operators: [op1, op2, op3, op4]      # config/operators/<name>.yaml
scenes:                              # config/scenes/<name>.yaml: trials per operator
  lined_up: 45
  triangle: 23
seed: 2021                           # every trial's seed derives from this, the operator and the scene
rest_s: 1.0                          # rest between trials in generated data (the live graph uses 5 s)
