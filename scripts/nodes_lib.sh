# scripts/nodes_lib.sh: sourced by graph.sh and replay.sh: run nodes as background processes, notice
# one that dies, stop them all (SIGTERM) with their exit status checked, check the bag is closed.
# The sourcing script sets me (its name for messages), logs (the log directory) and bag.
pids=() names=() failed=0
# a shell cannot trap a signal it was started with ignored (a background job of a script starts so)
if [ "$(trap -p INT)" = "trap -- '' SIGINT" ]; then
  echo "$me: SIGINT is ignored here (started in the background of a script): stop it with SIGTERM" >&2
fi
starting=""
run() { # name script args...: a node in the background (every process is, so that a signal to
  # this script is handled at once: bash runs a trap only between commands, or in `wait`)
  local name=$1; shift
  starting=$name
  "$@" > "$logs/$name.log" 2>&1 &
  pids+=($!) names+=("$name")
  starting=""
}
adopt_starting() { # a signal's trap can run between the fork above and the pids+= after it: the
  # node just forked ($!) is then in no list, and stop_all would leave it running on its own
  local pid last=${!:-}
  [ -n "$starting" ] && [ -n "$last" ] || return 0
  for pid in "${pids[@]}"; do [ "$pid" = "$last" ] && return 0; done
  pids+=("$last") names+=("$starting")
}
status_text() { # exit status -> words
  if [ "$1" -gt 128 ]; then echo "killed by signal $(kill -l "$(($1 - 128))" 2>/dev/null || echo $(($1 - 128)))"
  else echo "exit status $1"; fi
}
check_alive() { # a node that is no longer running before the end of the session failed
  local i
  for i in "${!pids[@]}"; do
    [ -n "${pids[$i]}" ] || continue
    if ! kill -0 "${pids[$i]}" 2>/dev/null; then
      wait "${pids[$i]}"; local rc=$?
      echo "$me: ${names[$i]} died before the end of the session ($(status_text $rc), see $logs/${names[$i]}.log)" >&2
      pids[$i]="" failed=1
    fi
  done
}
stop_all() { # SIGTERM to every node still running; each must stop with status 0 within 10 s (else SIGKILL).
  # Nodes stop on SIGTERM as on SIGINT (nodes.common.run_node). SIGINT would be missed by a node
  # still starting: a background process of a script starts with SIGINT ignored, until run_node
  # installs its handler.
  local i pid rc
  for pid in "${pids[@]}"; do [ -n "$pid" ] && kill -TERM "$pid" 2>/dev/null; done
  for i in "${!pids[@]}"; do
    pid=${pids[$i]}
    [ -n "$pid" ] || continue
    for _ in $(seq 100); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
    if kill -0 "$pid" 2>/dev/null; then
      echo "$me: ${names[$i]} did not stop within 10 s of SIGTERM; SIGKILL" >&2
      kill -KILL "$pid" 2>/dev/null
    fi
    wait "$pid"; rc=$?
    if [ $rc -ne 0 ]; then
      echo "$me: ${names[$i]} stopped with $(status_text $rc) (see $logs/${names[$i]}.log)" >&2
      failed=1
    fi
    pids[$i]=""
  done
}
check_bag() {
  if [ ! -f "$bag/metadata.yaml" ]; then
    echo "$me: the bag $bag was not closed (no metadata.yaml); what was flushed can be read after" \
         "python -m gaze_intent_nodes.bag.recover $bag" >&2
    failed=1
  fi
}
on_signal() {
  trap '' INT TERM
  adopt_starting
  echo "$me: stopping" >&2
  stop_all
  check_bag
  exit 130
}
trap on_signal INT TERM
