"""Run one command in two checkouts alternately and record each run's wall and CPU time.

The command is a template: ``{tree}`` becomes the checkout's path, ``{name}`` its label
and ``{i}`` the run's number (for output paths that must not collide). Runs alternate
ref, new, new, ref, ref, ... so that both see the same load; each run's CPU is its
process tree's (the children's rusage: user + system of everything it waited for).

    python reports/refactor_check/interleave.py --ref /work/wt-ref --new . --runs 5 \
        --out times.json -- make -C {tree} dataset SPEC=... BAGS=/work/data/x/{name}_{i}
"""
import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import time


def run_once(cmd, log):
    """(wall s, CPU s) of one run of `cmd` (a list), its output appended to `log`."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.monotonic()
    with open(log, "a") as f:
        rc = subprocess.run(cmd, stdout=f, stderr=subprocess.STDOUT).returncode
    wall = time.monotonic() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if rc != 0:
        sys.exit("interleave: %s exited with %d (log %s)" % (" ".join(cmd), rc, log))
    return wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--ref", required=True, help="the reference checkout")
    ap.add_argument("--new", required=True, help="the checkout under test")
    ap.add_argument("--runs", type=int, default=5, help="runs of each (default %(default)s)")
    ap.add_argument("--out", required=True, help="JSON file to write (the runs and medians)")
    ap.add_argument("cmd", nargs=argparse.REMAINDER, help="-- the command template")
    a = ap.parse_args(argv)
    template = a.cmd[1:] if a.cmd[:1] == ["--"] else a.cmd
    if not template:
        ap.error("no command after --")
    trees = {"ref": os.path.abspath(a.ref), "new": os.path.abspath(a.new)}
    runs = {"ref": [], "new": []}
    log = os.path.splitext(a.out)[0] + ".log"
    for i in range(a.runs):
        for name in (("ref", "new") if i % 2 == 0 else ("new", "ref")):
            cmd = [w.format(tree=trees[name], name=name, i=i) for w in template]
            load = os.getloadavg()[0]
            wall, cpu = run_once(cmd, log)
            runs[name].append({"wall_s": wall, "cpu_s": cpu, "load_1min_before": load})
            print("%s run %d: wall %.1f s, CPU %.1f s (load %.1f)" % (name, i, wall, cpu, load),
                  flush=True)
    summary = {}
    for what in ("wall_s", "cpu_s"):
        med = {n: statistics.median(r[what] for r in runs[n]) for n in runs}
        summary[what] = {"ref": med["ref"], "new": med["new"], "new_over_ref": med["new"] / med["ref"]}
        print("%s medians: ref %.1f, new %.1f: %.3f" % (what, med["ref"], med["new"],
                                                         med["new"] / med["ref"]))
    commits = {n: subprocess.run(["git", "-C", t, "rev-parse", "--short", "HEAD"],
                                 capture_output=True, text=True).stdout.strip()
               for n, t in trees.items()}
    with open(a.out, "w") as f:
        json.dump({"command": template, "trees": trees, "commits": commits, "summary": summary,
                   "runs": runs}, f, indent=2)


if __name__ == "__main__":
    main()
