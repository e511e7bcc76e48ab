# gaze_follower (nodes/gaze_follower.py): the head pose as a gaze source (seed 004's learner).
gaze_follower:
  ros__parameters:
    use_sim_time: true
    follower_file: ""      # start untrained; a saved follower (npz) to start from
    save_file: ""          # write the learned follower here when the node stops (never overwrites)
    learn: true            # learn from /gaze/sample while an eye tracker runs
    rate_hz: 100.0         # as the eye tracker
    sigma_deg: 8.0         # AoI sigma: about the follower's RMS error (make gaze-following-graph)
    seed: 0
