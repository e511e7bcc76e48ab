#!/usr/bin/env bash
# scripts/intent_estimator.sh [--ros-args ...]: node `intent_estimator` of package `gaze_intent_nodes` with config/intent_estimator.yaml.
# Extra arguments are passed through, e.g.  scripts/intent_estimator.sh --ros-args -p name:=value
trap 'exit 130' INT; trap 'exit 143' TERM      # see ros2run.sh
top=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
# ESTIMATOR=<model_kind> (make run ESTIMATOR=lstm) picks the estimator and its default model file
# (lstm: models/heatmap_M3.npz, the thesis' gaze + hand model; else models/<kind>.npz);
# ESTIMATOR_MODEL=<file> another model file.
extra=()
if [ -n "${ESTIMATOR:-}" ]; then
  case "$ESTIMATOR" in
    lstm) default_model="$top/models/heatmap_M3.npz";;
    *) default_model="$top/models/$ESTIMATOR.npz";;
  esac
  extra=(-p "model_kind:=$ESTIMATOR" -p "model_file:=${ESTIMATOR_MODEL:-$default_model}")
fi
exec "$top/scripts/ros2run.sh" gaze_intent_nodes intent_estimator --ros-args --params-file "$top/config/intent_estimator.yaml" "${extra[@]}" "$@"
