#!/usr/bin/env bash
# scripts/synthetic_operator.sh [--ros-args ...]: node `synthetic_operator` of package `teleop_sim_node` with config/synthetic_operator.yaml.
# Extra arguments are passed through, e.g.  scripts/synthetic_operator.sh --ros-args -p name:=value
trap 'exit 130' INT; trap 'exit 143' TERM      # see ros2run.sh
top=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
exec "$top/scripts/ros2run.sh" teleop_sim_node synthetic_operator --ros-args --params-file "$top/config/synthetic_operator.yaml" "$@"
