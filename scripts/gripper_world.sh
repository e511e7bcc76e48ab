#!/usr/bin/env bash
# scripts/gripper_world.sh [--ros-args ...]: node `gripper_world` of package `teleop_sim_node` with config/gripper_world.yaml.
# Extra arguments are passed through, e.g.  scripts/gripper_world.sh --ros-args -p name:=value
trap 'exit 130' INT; trap 'exit 143' TERM      # see ros2run.sh
top=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
exec "$top/scripts/ros2run.sh" teleop_sim_node gripper_world --ros-args --params-file "$top/config/gripper_world.yaml" "$@"
