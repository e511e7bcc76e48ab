# Node imitation_policy (seed 000, issue 18): the gaze MDN and a policy from make train-imitation.
# Paths are relative to the working directory (the repo when run by make / scripts).
imitation_policy:
  ros__parameters:
    mdn_file: "models/imitation/gaze_mdn.npz"
    policy_file: "models/imitation/gaze_policy_s0.npz"   # gaze-cropped keypose policy, seed 0
    rate_hz: 0.0          # 0: the policy's own rate (1 / replan_s of its model file)
    threads: 1
