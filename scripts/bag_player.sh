#!/usr/bin/env bash
# scripts/bag_player.sh [--ros-args ...]: node `bag_player` of package `gaze_intent_nodes` with config/bag_player.yaml.
# Extra arguments are passed through, e.g.  scripts/bag_player.sh --ros-args -p name:=value
trap 'exit 130' INT; trap 'exit 143' TERM      # see ros2run.sh
top=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
exec "$top/scripts/ros2run.sh" gaze_intent_nodes bag_player --ros-args --params-file "$top/config/bag_player.yaml" "$@"
