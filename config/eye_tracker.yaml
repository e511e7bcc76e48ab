# eye_tracker: the eye-tracker device node + AoI analysis (paper §3.3; PAPER_SPEC.md "Devices").
# An integer is taken for a double (-p rate_hz:=100); a key no parameter declares is refused.
eye_tracker:
  ros__parameters:
    use_sim_time: true
    source: sim              # sim: the operator model through the tracker model
    rate_hz: 100.0           # Pupil Core in the paper
    sigma_deg: 2.0           # gaze density of the AoI analysis, "the size of the human fovea"
    accuracy_deg: 0.6        # Pupil Core calibration accuracy
    drift_deg: 0.1           # slow drift on top of the calibration offset (RMS)
    drift_tau_s: 60.0
    precision_deg: 0.08      # RMS sample-to-sample (seed 001, Kassner et al. 2014)
    min_confidence: 0.6      # Pupil Capture's default confidence threshold
    dropout_rate_hz: 0.05    # short tracking losses per second
    dropout_mean_s: 0.05
    latency_s: 0.0
    eye_timeout_s: 0.1       # an eye stream older than this is a lost track
    seed: 0
    cylinder_sides: 16
    warn_period_s: 2.0
