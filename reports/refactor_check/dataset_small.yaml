# The make dataset timing of reports/refactor_check/README.md: one operator, one scene layout.
name: small
operators: [op1]
scenes:
  lined_up: 3
seed: 7
rest_s: 1.0
