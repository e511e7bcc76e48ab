#!/usr/bin/env bash
# scripts/replay.sh BAG [OUT]: replay a recorded session into intent_estimator and
# arbitration (separate processes, sim time from the bag) and record what they
# publish to OUT (default: BAG_replay_<date>_<time>). Needs a model: make train.
# Extra nodes' parameters come from config/intent_estimator.yaml and config/arbitration.yaml.
set -uo pipefail
top=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
# shellcheck disable=SC1091
source "$top/tools/env.sh"
bag=${1:?usage: scripts/replay.sh BAG [OUT]}
out=${2:-${bag%/}_replay_$(date +%Y%m%d_%H%M%S)}
if [ -e "$out" ]; then echo "replay.sh: $out exists; a bag is never overwritten" >&2; exit 2; fi
logs="$out.logs"; mkdir -p "$logs"
pids=()
"$top/scripts/bag_recorder.sh" -p "output:=$out" \
  -p "topics:=['/clock','/intent/estimate','/arbitration/command','/arbitration/state']" > "$logs/bag_recorder.log" 2>&1 &
pids+=($!)
"$top/scripts/intent_estimator.sh" > "$logs/intent_estimator.log" 2>&1 & pids+=($!)
"$top/scripts/arbitration.sh" > "$logs/arbitration.log" 2>&1 & pids+=($!)
trap 'for p in "${pids[@]}"; do kill -INT "$p" 2>/dev/null; done; exit 130' INT TERM
"$top/scripts/bag_player.sh" -p "bag:=$bag" -p publish_clock:=true -p start_delay_s:=0.5 -p wait_for_subscribers_s:=30.0 \
  -p "topics:=['/world/scene','/world/gripper/pose','/gaze/aoi','/teleop/controller/pose','/teleop/controller/joy']" \
  > "$logs/bag_player.log" 2>&1
rc=$?
sleep 1
# SIGINT, as Ctrl-C; a node still running after 10 s gets SIGTERM, after 5 s more SIGKILL (named on stderr)
names=(bag_recorder intent_estimator arbitration)
for p in "${pids[@]}"; do kill -INT "$p" 2>/dev/null; done
for i in "${!pids[@]}"; do
  p=${pids[$i]}
  for _ in $(seq 100); do kill -0 "$p" 2>/dev/null || break; sleep 0.1; done
  if kill -0 "$p" 2>/dev/null; then
    echo "replay.sh: ${names[$i]} did not stop on SIGINT within 10 s; SIGTERM" >&2
    kill -TERM "$p" 2>/dev/null
    for _ in $(seq 50); do kill -0 "$p" 2>/dev/null || break; sleep 0.1; done
    kill -0 "$p" 2>/dev/null && { echo "replay.sh: ${names[$i]} still running; SIGKILL" >&2; kill -KILL "$p" 2>/dev/null; }
  fi
done
wait
[ $rc -eq 0 ] || { echo "replay.sh: player failed (see $logs/bag_player.log)" >&2; exit 1; }
echo "$out"
