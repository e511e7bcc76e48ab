# Node `arbitration` (gaze_intent_nodes): blends assistance into the user's command.
/**:
  ros__parameters:
    use_sim_time: true
    mode: "off"        # off = pure teleoperation (user's command passed through)
