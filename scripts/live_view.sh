#!/usr/bin/env bash
# scripts/live_view.sh [--ros-args ...]: node `live_view` of package `gaze_intent_nodes` with config/live_view.yaml.
# Extra arguments are passed through, e.g.  scripts/live_view.sh --ros-args -p name:=value
trap 'exit 130' INT; trap 'exit 143' TERM      # see ros2run.sh
top=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
exec "$top/scripts/ros2run.sh" gaze_intent_nodes live_view --ros-args --params-file "$top/config/live_view.yaml" "$@"
