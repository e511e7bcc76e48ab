#!/usr/bin/env bash
# scripts/eye_tracker.sh [--ros-args ...]: node `eye_tracker` of package `gaze_intent_nodes` with config/eye_tracker.yaml.
# Extra arguments are passed through, e.g.  scripts/eye_tracker.sh --ros-args -p name:=value
trap 'exit 130' INT; trap 'exit 143' TERM      # see ros2run.sh
top=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
exec "$top/scripts/ros2run.sh" gaze_intent_nodes eye_tracker --ros-args --params-file "$top/config/eye_tracker.yaml" "$@"
