#!/usr/bin/env bash
# scripts/arbitration.sh [--ros-args ...]: node `arbitration` of package `gaze_intent_nodes` with config/arbitration.yaml.
# Extra arguments are passed through, e.g.  scripts/arbitration.sh --ros-args -p name:=value
trap 'exit 130' INT; trap 'exit 143' TERM      # see ros2run.sh
top=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
exec "$top/scripts/ros2run.sh" gaze_intent_nodes arbitration --ros-args --params-file "$top/config/arbitration.yaml" "$@"
