#!/usr/bin/env bash
# scripts/vr_teleop.sh [--ros-args ...]: node `vr_teleop` of package `teleop_sim_node` with config/vr_teleop.yaml.
# Extra arguments are passed through, e.g.  scripts/vr_teleop.sh --ros-args -p name:=value
trap 'exit 130' INT; trap 'exit 143' TERM      # see ros2run.sh
top=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
exec "$top/scripts/ros2run.sh" teleop_sim_node vr_teleop --ros-args --params-file "$top/config/vr_teleop.yaml" "$@"
