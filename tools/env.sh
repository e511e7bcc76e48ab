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
# Discovery stays on this host. LOCALHOST still binds DDS sockets on every interface (README, Security);
# GAZE_INTENT_DDS_LOOPBACK=1 binds them to 127.0.0.1 only with config/dds/loopback.xml, which keeps
# discovery on this host by itself and needs the range SUBNET: under LOCALHOST rmw_fastrtps replaces
# the profile's transports with its own (Fast DDS 2.14 reads FASTRTPS_*, 3.x FASTDDS_*).
if [ "${GAZE_INTENT_DDS_LOOPBACK:-0}" = 1 ]; then
  export FASTRTPS_DEFAULT_PROFILES_FILE="$_gi_top/config/dds/loopback.xml"
  export FASTDDS_DEFAULT_PROFILES_FILE="$FASTRTPS_DEFAULT_PROFILES_FILE"
  export ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET
else
  export ROS_AUTOMATIC_DISCOVERY_RANGE=${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}
fi
export GAZE_INTENT_ROOT="$_gi_top"
unset _gi_top
