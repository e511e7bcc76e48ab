"""Gaze devices without ROS: the eye-tracker model (tracker) and the Pupil Core source (pupil)."""
