#!/usr/bin/env bash
# scripts/gaze_follower.sh [--ros-args ...]: node `gaze_follower` of package `gaze_intent_nodes` with config/gaze_follower.yaml.
# Extra arguments are passed through, e.g.  scripts/gaze_follower.sh --ros-args -p name:=value
trap 'exit 130' INT; trap 'exit 143' TERM      # see ros2run.sh
top=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
exec "$top/scripts/ros2run.sh" gaze_intent_nodes gaze_follower --ros-args --params-file "$top/config/gaze_follower.yaml" "$@"
