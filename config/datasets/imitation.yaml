# The image dataset of seed 000 (issue 18): every operator in both scenes, the operator's
# view recorded at 10 Hz (make it with --view-rate 10). op1 / op2 train the gaze MDN and the
# policies, op3 / op4 are the held-out operators.
name: imitation
operators: [op1, op2, op3, op4]
scenes:
  lined_up: 3
  triangle: 3
seed: 18
rest_s: 1.0
