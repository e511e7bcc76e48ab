# A tiny dataset for tests and quick checks: 2 operators, 3 trials per scene.
name: smoke
operators: [op1, op3]
scenes:
  lined_up: 3
  triangle: 3
seed: 7
rest_s: 1.0
