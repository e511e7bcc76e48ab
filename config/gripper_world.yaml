# Parameters of the gripper_world node (teleop_sim_node/nodes/gripper_world.py).
# Not `/**`: every other node runs with use_sim_time: true, but the world is the one that
# publishes /clock; on sim time its own timer would wait for a /clock that never comes.
# It ticks on a steady wall timer and refuses use_sim_time: true at start-up.
gripper_world:
  ros__parameters:
    use_sim_time: false
    scene: lined_up               # config/scenes/<scene>.yaml (or a path)
    time_step: 0.01               # [s] per stepSimulation call
    substeps: 3                   # solver sub-steps per time_step (3.3 ms; Bullet's default is 4.2 ms)
    publish_rate: 100.0           # [Hz, sim time] /clock, /world/scene, /world/gripper/pose
    real_time_factor: 1.0         # 1 = wall clock; larger runs faster (see bench/results/world.json)
    rest_duration: 5.0            # [s] paper §3.2: "a resting time of 5 s"
    schedule_trials: 0            # 0: wait for /world/start_trial; N: run N random trials unattended
    schedule_scenes: [lined_up, triangle]
    seed: 1
    start_when_matched: ""        # 'TOPIC:COUNT,...': hold sim time at 0 until the world's endpoints have
                                  # that many DDS matches (scripts/graph.sh sets it); "" = start at once
    start_settle_s: 0.5           # [s wall] after those matches, before the first tick
    start_timeout_s: 60.0         # [s wall] exit 1 naming what is missing (matches or start_gate topics)
    start_gate: ""                # 'TOPIC,...' of /arbitration/command, /gaze/aoi: a pre-roll (clock, scene,
                                  # gripper; no trial) until they have been arriving start_gate_s; graph.sh sets it
    start_gate_s: 0.5             # [s sim]
    max_command_lag_s: 0.5        # [s sim] hold sim time while /arbitration/command lags the world by more
                                  # (a starved controller chain: the world slows to its pace); 0 = never
    camera_rate: 0.0              # [Hz sim] the operator's view on /operator/view (+ camera_info); 0 = off
    camera_width: 160             # [px] also the size datagen --view-rate renders
    camera_height: 120
    camera_jpeg_quality: 90
