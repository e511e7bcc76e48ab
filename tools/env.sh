# Source me: puts the venv and the built workspace on this shell's path.
#   source tools/env.sh
_gi_top=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
export VIRTUAL_ENV="$_gi_top/.venv"
export PATH="$VIRTUAL_ENV/bin:$PATH"
export AMENT_PREFIX_PATH="$VIRTUAL_ENV${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}"
# colcon's setup.bash reads unset variables: source it without nounset
case $- in *u*) _gi_nounset=1; set +u;; *) _gi_nounset=0;; esac
# shellcheck disable=SC1091
source "$_gi_top/ros2_ws/install/setup.bash"
[ "$_gi_nounset" = 1 ] && set -u
unset _gi_nounset
export RMW_IMPLEMENTATION=${RMW_IMPLEMENTATION:-rmw_fastrtps_cpp}
export ROS_AUTOMATIC_DISCOVERY_RANGE=${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}
export GAZE_INTENT_ROOT="$_gi_top"
unset _gi_top
