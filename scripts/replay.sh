#!/usr/bin/env bash
# scripts/replay.sh BAG [OUT]: replay a recorded session into intent_estimator and
# arbitration (separate processes, sim time from the bag) and record what they
# publish to OUT (default: BAG_replay_<date>_<time>). Needs a model: make train.
# Extra nodes' parameters come from config/intent_estimator.yaml and config/arbitration.yaml.
# Prints OUT on the last line, and exits 0, only if every node ran to the end, stopped cleanly
# and OUT is closed; else names what failed and exits 1 (130 after Ctrl-C, which stops all at once).
set -uo pipefail
trap 'exit 130' INT; trap 'exit 143' TERM      # until the nodes run (see ros2run.sh)
top=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
# shellcheck disable=SC1091
source "$top/tools/env.sh"
bag=${1:?usage: scripts/replay.sh BAG [OUT]}
out=${2:-${bag%/}_replay_$(date +%Y%m%d_%H%M%S)}
if [ -e "$out" ]; then echo "replay.sh: $out exists; a bag is never overwritten" >&2; exit 2; fi
logs="$out.logs"; mkdir -p "$logs"
me=replay.sh
played=$bag bag=$out     # nodes_lib.sh checks $bag: the recording
# shellcheck source=scripts/nodes_lib.sh
source "$top/scripts/nodes_lib.sh"
run bag_recorder "$top/scripts/bag_recorder.sh" -p "output:=$out" \
  -p "topics:=['/clock','/intent/estimate','/arbitration/command','/arbitration/state']"
run intent_estimator "$top/scripts/intent_estimator.sh"
run arbitration "$top/scripts/arbitration.sh"
run bag_player "$top/scripts/bag_player.sh" -p "bag:=$played" -p publish_clock:=true -p start_delay_s:=0.5 \
  -p wait_for_subscribers_s:=30.0 \
  -p "topics:=['/world/scene','/world/gripper/pose','/gaze/aoi','/teleop/controller/pose','/teleop/controller/joy']"
player_pid=$!
wait $player_pid
rc=$?
pids[${#pids[@]}-1]=""     # the player has ended; the others must still be running
check_alive
sleep 1   # let the recorder take the last messages off the wire
stop_all
check_bag
[ $rc -eq 0 ] || { echo "replay.sh: player failed with $(status_text $rc) (see $logs/bag_player.log)" >&2; failed=1; }
[ $failed -eq 0 ] || exit 1
echo "$out"
