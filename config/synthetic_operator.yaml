# Node `synthetic_operator` (teleop_sim_node): the human model (eyes + hand).
# profile: one of config/operators/*.yaml (schema: teleop_sim_node/operator/profile.py);
# the path is relative to the working directory (scripts run from the repo root).
/**:
  ros__parameters:
    use_sim_time: true
    profile: "config/operators/op1.yaml"
    seed: 1
    rate_hz: 100.0     # [Hz] /operator/eye and /operator/hand; the model behaves the same at >= 50 Hz. Sim-time
                       # timers fire at most once per /clock tick (100 Hz from the world), so more is not possible live
    publish_head: false  # /operator/head for the head-pose gaze source (scripts/gaze_follower.sh)
