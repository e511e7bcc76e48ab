# Node `vr_teleop` (teleop_sim_node): the VR controller device.
/**:
  ros__parameters:
    use_sim_time: true
    source: "sim"                 # sim: replay /operator/hand (an OpenVR source can be added in operator/devices.py)
    rate_hz: 90.0                 # HTC Vive controller rate
    latency_s: 0.02               # motion-to-report latency [s]
    position_noise_m: 0.0003      # Lighthouse jitter, rms per axis (sub-mm)
    orientation_noise_rad: 0.0005
    seed: 1
