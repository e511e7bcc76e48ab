# Operator 4: a style between the two (seed 001 §4.2.1): a gripper follower that often returns
# to the target; short fixations, a slow start but fast, less precise movements, a long grasp
# check, overshoots in depth, blinks often. Its own parameters, not op2's with noise: only the
# behaviour is calibrated (docs/CALIBRATION.md).
# Schema and sources: src/teleop_sim_node/teleop_sim_node/operator/profile.py.
# Tuned with: python -m gaze_intent_experiments.calibration (see its docstring).
name: op4
style: gripper_follower
description: 'between the styles: follows the gripper but returns to the target often; short fixations, slow start, fast and less precise, overshoots in depth'
gaze:
  fixation_mean_s: 0.24   # short dwells (op2 0.28)
  fixation_shape: 4.0   # more variable durations
  fixation_min_s: 0.08
  glance_fixation_mean_s: 0.18
  planning_glance_mean_s: 0.5   # long planning glance
  cue_latency_mean_s: 0.3   # slow to start
  cue_latency_sd_s: 0.08
  reach_monitor_prob: 0.4
  reach_shift_prob: 0.45
  follower_target_prob: 0.7   # returns to the target often (op2 0.5)
  distractor_glance_prob: 2.4   # more distractor glances
  distractor_distance_m: 0.15
  final_approach_dist_m: 0.12
  grasp_check_extra_s: 0.7   # long grasp check
  place_monitor_prob: 0.35
  place_distractor_prob: 0.03
  rest_scan_radius_m: 0.3
  saccade_slope_s_per_deg: 0.0022
  saccade_intercept_s: 0.021
  saccade_gain: 0.92
  saccade_gain_sd: 0.06
  corrective_threshold_deg: 1.0
  corrective_latency_s: 0.13
  fixation_jitter_frac: 0.35
  drift_deg_per_sqrt_s: 0.2
  pursuit_gain: 0.9
  pursuit_speed_deg_s: 3.0
  blink_rate_per_min: 20.0   # blinks often
  blink_task_factor: 0.6
  blink_duration_mean_s: 0.15
  blink_duration_sd_s: 0.03
hand:
  onset_after_gaze_s: 0.25
  onset_sd_s: 0.12
  fitts_a_s: 0.28   # fast movements
  fitts_b_s: 0.19
  fitts_width_m: 0.05
  duration_sd_frac: 0.16
  endpoint_sd_frac: 0.04   # less precise
  path_curvature_frac: 0.05
  approach_back_m: 0.08
  approach_up_m: 0.1
  grasp_depth_m: 0.06
  correction_threshold_m: 0.014
  correction_gain: 0.85
  correction_duration_s: 0.3
  correction_dwell_s: 0.15
  max_corrections: 4
  trigger_press_s: 0.1
  grasp_settle_s: 0.25
  lift_height_m: 0.08
  lift_duration_s: 0.5
  lift_detect_m: 0.02
  max_grasp_attempts: 3
  regrasp_back_m: 0.06
  final_approach_speed_m_s: 0.18
  bump_detect_m: 0.012
  bump_reaction_s: 0.25
  max_bumps: 2
  transport_clearance_m: 0.06
  place_release_height_m: 0.01
  place_tolerance_m: 0.03
  retract_height_m: 0.1
  rest_tolerance_m: 0.02
  tremor_amplitude_m: 0.0005
  drift_amplitude_m: 0.003
  orientation_sd_rad: 0.03
  orientation_sway_rad: 0.01
perception:
  localisation_sd_deg: 0.75
  depth_gain: 3.0
  depth_bias_frac: 0.03   # targets seem farther (overshoots)
  relative_sd_deg: 0.3
  eccentricity_gain: 0.3
  occlusion_gain: 1.6
# Response to assistance (operator/response.py; only while assistance is on). Plausible ranges and
# sources in operator/profile.py ResponseParams; values set inside them, not tuned on the closed loop.
response:
  reaction_time_s: 0.14
  agree_angle_deg: 50.0
  resist_deviation_m: 0.03
  trust_gain_per_s: 1.5
  trust_recovery_s: 1.5
# the head (no eye tracker needed to see it): an individual habit, not calibrated to the paper
head:
  follow_gain: 0.35   # eyes do most of the work
  eye_only_range_deg: 12
  time_constant_s: 0.2
  sway_sd_deg: 1
  sway_time_s: 1
