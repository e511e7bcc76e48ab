# Operator 2: gripper follower (seed 001 §4.2.1), skilled.
# Schema and sources: src/teleop_sim_node/teleop_sim_node/operator/profile.py.
# Tuned with: python -m gaze_intent_experiments.calibration (see its docstring).
name: op2
style: gripper_follower
description: gripper follower, skilled; glances at the target, then follows the gripper
gaze:
  fixation_mean_s: 0.28
  fixation_shape: 5.0
  fixation_min_s: 0.08
  glance_fixation_mean_s: 0.22
  planning_glance_mean_s: 0.38
  cue_latency_mean_s: 0.22
  cue_latency_sd_s: 0.05
  reach_monitor_prob: 0.5
  reach_shift_prob: 0.45
  follower_target_prob: 0.5
  distractor_glance_prob: 1.8
  distractor_distance_m: 0.15
  final_approach_dist_m: 0.12
  grasp_check_extra_s: 0.55
  place_monitor_prob: 0.5
  place_distractor_prob: 0.03
  rest_scan_radius_m: 0.3
  saccade_slope_s_per_deg: 0.0022
  saccade_intercept_s: 0.021
  saccade_gain: 0.92
  saccade_gain_sd: 0.06
  corrective_threshold_deg: 1.0
  corrective_latency_s: 0.13
  fixation_jitter_frac: 0.35
  drift_deg_per_sqrt_s: 0.15
  pursuit_gain: 0.9
  pursuit_speed_deg_s: 3.0
  blink_rate_per_min: 15.0
  blink_task_factor: 0.6
  blink_duration_mean_s: 0.15
  blink_duration_sd_s: 0.03
hand:
  onset_after_gaze_s: 0.2
  onset_sd_s: 0.08
  fitts_a_s: 0.3
  fitts_b_s: 0.2
  fitts_width_m: 0.05
  duration_sd_frac: 0.12
  endpoint_sd_frac: 0.03
  path_curvature_frac: 0.05
  approach_back_m: 0.08
  approach_up_m: 0.1
  grasp_depth_m: 0.06
  correction_threshold_m: 0.012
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
  final_approach_speed_m_s: 0.15
  bump_detect_m: 0.012
  bump_reaction_s: 0.25
  max_bumps: 2
  transport_clearance_m: 0.06
  place_release_height_m: 0.01
  place_tolerance_m: 0.03
  retract_height_m: 0.1
  rest_tolerance_m: 0.02
  tremor_amplitude_m: 0.0003
  drift_amplitude_m: 0.002
  orientation_sd_rad: 0.03
  orientation_sway_rad: 0.01
perception:
  localisation_sd_deg: 0.7
  depth_gain: 2.8
  depth_bias_frac: -0.02
  relative_sd_deg: 0.25
  eccentricity_gain: 0.3
  occlusion_gain: 1.6
# Response to assistance (operator/response.py; only while assistance is on). Plausible ranges and
# sources in operator/profile.py ResponseParams; values set inside them, not tuned on the closed loop.
response:
  reaction_time_s: 0.13
  agree_angle_deg: 45.0
  resist_deviation_m: 0.02
  trust_gain_per_s: 1.2
  trust_recovery_s: 2.0
# the head (no eye tracker needed to see it): an individual habit, not calibrated to the paper
head:
  follow_gain: 0.45   # moves the head little
  eye_only_range_deg: 10
  time_constant_s: 0.3
  sway_sd_deg: 0.8
  sway_time_s: 1
