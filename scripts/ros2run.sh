#!/usr/bin/env bash
# ros2run.sh PKG EXE [ARGS...]: run a node the way `ros2 run` does.
# Uses `ros2 run` when a ros2 CLI exists (a full ROS 2 install); otherwise finds
# PREFIX/lib/PKG/EXE on AMENT_PREFIX_PATH, which is what `ros2 run` does (there
# is no ros2 CLI on PyPI). Sources this workspace first.
set -euo pipefail
# A SIGINT/SIGTERM that reaches this script before it execs the node ends it (130/143): without
# a trap, a SIGINT that came about 10 ms after the start was seen lost, and the node started
# afterwards ran on. exec resets the traps: the node starts with the default dispositions and
# installs its own handlers.
trap 'exit 130' INT; trap 'exit 143' TERM
top=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
pkg=$1 exe=$2
shift 2
if [ -z "${GAZE_INTENT_ROOT:-}" ]; then
  # shellcheck disable=SC1091
  source "$top/tools/env.sh"
fi
# nodes do many small matrix products at device rates: BLAS threads only contend
# with the other nodes' processes on a small machine (measured in bench/bench_hmm.py)
export OPENBLAS_NUM_THREADS=${OPENBLAS_NUM_THREADS:-1}
if command -v ros2 >/dev/null 2>&1; then
  exec ros2 run "$pkg" "$exe" "$@"
fi
IFS=: read -r -a prefixes <<< "${AMENT_PREFIX_PATH:-}"
for prefix in "${prefixes[@]}"; do
  if [ -x "$prefix/lib/$pkg/$exe" ]; then
    exec "$prefix/lib/$pkg/$exe" "$@"
  fi
done
echo "ros2run.sh: no executable '$exe' in package '$pkg' on AMENT_PREFIX_PATH (run make setup)" >&2
exit 1
