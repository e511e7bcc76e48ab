#!/usr/bin/env bash
# scripts/graph.sh: the whole live graph, every node its own process over Fast DDS.
#
#   scripts/graph.sh [--trials N] [--scenes lined_up,triangle] [--profile config/operators/op1.yaml]
#                    [--bag bags/NAME] [--rtf 1.0] [--rest 5.0] [--seed 1] [--estimator] [--mode off]
#                    [--max-lag S]
#
# Starts bag_recorder, eye_tracker, synthetic_operator, vr_teleop, arbitration
# (and intent_estimator with --estimator), then gripper_world, which owns /clock
# and runs N trials (alternating over the scenes) and exits; then every other
# node gets SIGTERM and the recorder closes the bag. Ctrl-C (SIGINT or SIGTERM to
# this script, or to its process group) stops all of them the same way at once.
# Logs go to <bag>.logs/. Prints the bag path on the last line, and exits 0, only
# if every node ran to the end and stopped cleanly and the bag is closed; else it
# names what failed on stderr and exits 1 (130 after Ctrl-C). --max-lag S: the world
# holds sim time while its controllers lag more than S sim seconds (its max_command_lag_s).
set -uo pipefail
trap 'exit 130' INT; trap 'exit 143' TERM      # until the nodes run (see ros2run.sh)
top=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
# shellcheck disable=SC1091
source "$top/tools/env.sh"
trials=4 scenes="lined_up,triangle" profile="$top/config/operators/op1.yaml" rtf=1.0 rest=5.0 seed=1
bag="" estimator=0 mode=off max_lag=""
while [ $# -gt 0 ]; do
  case "$1" in
    --trials) trials=$2; shift 2;;
    --scenes) scenes=$2; shift 2;;
    --profile) profile=$2; shift 2;;
    --bag) bag=$2; shift 2;;
    --rtf) rtf=$2; shift 2;;
    --rest) rest=$2; shift 2;;
    --seed) seed=$2; shift 2;;
    --estimator) estimator=1; shift;;
    --mode) mode=$2; shift 2;;
    --max-lag) max_lag=$2; shift 2;;
    -h|--help) sed -n '2,16p' "$0"; exit 0;;
    *) echo "graph.sh: unknown option $1" >&2; exit 2;;
  esac
done
if [ -z "$bag" ]; then
  bag="$top/bags/session_$(date +%Y%m%d_%H%M%S)"
fi
if [ -e "$bag" ]; then echo "graph.sh: $bag exists; a bag is never overwritten" >&2; exit 2; fi
logs="$bag.logs"
mkdir -p "$logs"
participant=$(basename "$profile" .yaml)
scene_list="[$(echo "$scenes" | sed 's/,/, /g')]"
me=graph.sh
# shellcheck source=scripts/nodes_lib.sh
source "$top/scripts/nodes_lib.sh"

run bag_recorder "$top/scripts/bag_recorder.sh" -p "output:=$bag" -p "participant:=$participant"
run eye_tracker "$top/scripts/eye_tracker.sh" -p "seed:=$((seed + 3))"
run synthetic_operator "$top/scripts/synthetic_operator.sh" -p "profile:=$profile" -p "seed:=$((seed + 1))"
run vr_teleop "$top/scripts/vr_teleop.sh" -p "seed:=$((seed + 2))"
run arbitration "$top/scripts/arbitration.sh" -p "mode:='$mode'"
if [ "$estimator" = 1 ]; then run intent_estimator "$top/scripts/intent_estimator.sh"; fi
# the world starts /clock last, once every node subscribes to what it needs: no node misses
# the first samples (subscriber counts: the recorder takes every topic). The world itself then
# waits for its endpoints' DDS matches (start_when_matched), then runs a pre-roll (clock, scene and
# gripper, no trial) until the controller chain's commands and the eye tracker's samples have been
# arriving for 0.5 s (start_gate): under load a pair of participants can discover each other
# seconds late, and a node that heard /clock or /operator/hand late would miss the first trial.
est=0; [ "$estimator" = 1 ] && est=1
python -m gaze_intent_nodes.tools.wait_for_graph --timeout 90 \
  /world/scene:$((4 + est)) /world/gripper/pose:4 /operator/eye:2 /operator/hand:2 /intent/estimate:$((1 + est)) \
  /teleop/controller/pose:2 /teleop/controller/joy:$((2 + est)) /arbitration/command:1 \
  /gaze/aoi:$((1 + est)) /clock:$((5 + est)) > "$logs/wait_for_graph.log" 2>&1 &
wait_pid=$!
trap 'kill -TERM $wait_pid 2>/dev/null; on_signal' INT TERM
wait $wait_pid || { echo "graph.sh: nodes did not come up (see $logs/)" >&2; check_alive; stop_all; exit 1; }
trap on_signal INT TERM
check_alive
if [ $failed -ne 0 ]; then stop_all; exit 1; fi
run gripper_world "$top/scripts/gripper_world.sh" -p "schedule_trials:=$trials" -p "schedule_scenes:=$scene_list" \
  -p "real_time_factor:=$rtf" -p "rest_duration:=$rest" -p "seed:=$seed" -p exit_when_done:=true \
  -p "start_when_matched:=/clock:$((5 + est)),/world/scene:$((4 + est)),/world/gripper/pose:4,/arbitration/command:1" \
  -p "start_gate:=/arbitration/command,/gaze/aoi" ${max_lag:+-p "max_command_lag_s:=$max_lag"}
world_pid=$!
wait $world_pid
world_rc=$?
pids[${#pids[@]}-1]=""     # the world has ended; the others must still be running
check_alive
sleep 0.5  # let the recorder take the last messages off the wire
stop_all
check_bag
for name in "${names[@]}"; do
  grep -E "Traceback|error:" "$logs/$name.log" >/dev/null 2>&1 && \
    echo "graph.sh: $name reported errors, see $logs/$name.log" >&2
done
if [ $world_rc -ne 0 ]; then
  echo "graph.sh: gripper_world exited with $(status_text $world_rc) (see $logs/gripper_world.log)" >&2; failed=1
fi
[ $failed -eq 0 ] || exit 1
echo "$bag"
