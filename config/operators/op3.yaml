# Operator 3: a style between the two (seed 001 §4.2.1): target-oriented scanpath, but a heavy
# monitor of the gripper in reach and transport; long, steady fixations, a short planning glance
# and grasp check, few distractor glances; slow, careful hand with a compressed depth judgement.
# Its own parameters, not op1's with noise: only the behaviour is calibrated (docs/CALIBRATION.md).
# Schema and sources: src/teleop_sim_node/teleop_sim_node/operator/profile.py.
# Tuned with: python -m gaze_intent_experiments.calibration (see its docstring).
name: op3
style: target_oriented
description: 'between the styles: target-oriented scanpath with heavy gripper monitoring; long fixations, slow and careful, judges depth short'
gaze:
  fixation_mean_s: 0.4   # long dwells (op1 0.32)
  fixation_shape: 7.0   # steadier durations
  fixation_min_s: 0.08
  glance_fixation_mean_s: 0.26
  planning_glance_mean_s: 0.3   # short planning glance
  cue_latency_mean_s: 0.27
  cue_latency_sd_s: 0.07
  reach_monitor_prob: 0.95   # nearly every shift goes to the gripper
  reach_shift_prob: 0.8   # shifts away from the target often
  follower_target_prob: 0.3
  distractor_glance_prob: 1.0   # few distractor glances
  distractor_distance_m: 0.15
  final_approach_dist_m: 0.12
  grasp_check_extra_s: 0.3   # short grasp check
  place_monitor_prob: 0.75   # watches the load in transport
  place_distractor_prob: 0.03
  rest_scan_radius_m: 0.3
  saccade_slope_s_per_deg: 0.0022
  saccade_intercept_s: 0.021
  saccade_gain: 0.92
  saccade_gain_sd: 0.06
  corrective_threshold_deg: 1.0
  corrective_latency_s: 0.13
  fixation_jitter_frac: 0.35
  drift_deg_per_sqrt_s: 0.12
  pursuit_gain: 0.9
  pursuit_speed_deg_s: 3.0
  blink_rate_per_min: 10.0
  blink_task_factor: 0.6
  blink_duration_mean_s: 0.15
  blink_duration_sd_s: 0.03
hand:
  onset_after_gaze_s: 0.35   # waits longer before moving
  onset_sd_s: 0.1
  fitts_a_s: 0.45   # slow movements
  fitts_b_s: 0.26
  fitts_width_m: 0.05
  duration_sd_frac: 0.12
  endpoint_sd_frac: 0.035
  path_curvature_frac: 0.05
  approach_back_m: 0.08
  approach_up_m: 0.1
  grasp_depth_m: 0.06
  correction_threshold_m: 0.012
  correction_gain: 0.85
  correction_duration_s: 0.3
  correction_dwell_s: 0.2   # looks longer between corrections
  max_corrections: 4
  trigger_press_s: 0.1
  grasp_settle_s: 0.25
  lift_height_m: 0.08
  lift_duration_s: 0.5
  lift_detect_m: 0.02
  max_grasp_attempts: 3
  regrasp_back_m: 0.06
  final_approach_speed_m_s: 0.12   # careful final approach
  bump_detect_m: 0.012
  bump_reaction_s: 0.25
  max_bumps: 2
  transport_clearance_m: 0.06
  place_release_height_m: 0.01
  place_tolerance_m: 0.03
  retract_height_m: 0.1
  rest_tolerance_m: 0.02
  tremor_amplitude_m: 0.0004
  drift_amplitude_m: 0.002
  orientation_sd_rad: 0.03
  orientation_sway_rad: 0.01
perception:
  localisation_sd_deg: 0.7
  depth_gain: 2.9   # between op1 2.6 and the noisiest 3.2
  depth_bias_frac: -0.06   # targets seem nearer (depth compression)
  relative_sd_deg: 0.25
  eccentricity_gain: 0.3
  occlusion_gain: 1.6
# Response to assistance (operator/response.py; only while assistance is on). Plausible ranges and
# sources in operator/profile.py ResponseParams; values set inside them, not tuned on the closed loop.
response:
  reaction_time_s: 0.18
  agree_angle_deg: 40.0
  resist_deviation_m: 0.025
  trust_gain_per_s: 0.8
  trust_recovery_s: 3.0
# the head (no eye tracker needed to see it): an individual habit, not calibrated to the paper
head:
  follow_gain: 0.7   # turns the head with the eyes
  eye_only_range_deg: 6
  time_constant_s: 0.3
  sway_sd_deg: 0.5
  sway_time_s: 2
