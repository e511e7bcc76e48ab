#!/usr/bin/env bash
# scripts/intent_estimator.sh [--ros-args ...]: node `intent_estimator` of package `gaze_intent_nodes` with config/intent_estimator.yaml.
# Extra arguments are passed through, e.g.  scripts/intent_estimator.sh --ros-args -p name:=value
top=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
exec "$top/scripts/ros2run.sh" gaze_intent_nodes intent_estimator --ros-args --params-file "$top/config/intent_estimator.yaml" "$@"
