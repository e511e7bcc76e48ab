"""Where the sessions of a dataset run: local processes (the default) or a Ray cluster.

    for result in run_jobs(run_session, jobs, workers=2, executor=pick_executor(None)):
        ...

`local` is a multiprocessing pool of `workers` spawned processes. `ray` submits one task
per job: to the cluster at RAY_ADDRESS when it is set, otherwise to a local Ray instance
of `workers` CPUs started for the run (or the one the caller has initialised already).
Every job is a pure function of its arguments (a session's bag depends only on its
BagJob), so the bags are the same on either executor; results come back in completion
order. On a cluster, every node needs this workspace (the same code and config/) and the
output directory on a file system they share, because each task writes its bag where
the job says.
"""
import multiprocessing as mp
import os
from typing import Callable, Iterable, Iterator, Optional

EXECUTORS = ("local", "ray")


class ExecutorError(RuntimeError):
    """The executor cannot run (e.g. ray is not installed)."""


def pick_executor(name: Optional[str]) -> str:
    """The executor to use: `name` if given, else `ray` when RAY_ADDRESS is set, else `local`."""
    if name is None:
        return "ray" if os.environ.get("RAY_ADDRESS") else "local"
    if name not in EXECUTORS:
        raise ExecutorError("executor %r: expected one of %s" % (name, ", ".join(EXECUTORS)))
    return name


def run_jobs(fn: Callable, jobs: Iterable, workers: int = 2, executor: str = "local") -> Iterator:
    """fn(job) for every job, yielded as each finishes."""
    jobs = list(jobs)
    if executor == "ray":
        yield from _run_ray(fn, jobs, workers)
        return
    with mp.get_context("spawn").Pool(max(1, int(workers))) as pool:
        yield from pool.imap_unordered(fn, jobs)


def _run_ray(fn, jobs, workers):
    try:
        import ray
    except ImportError:
        raise ExecutorError("executor ray: the ray package is not installed "
                            "(pip install -r requirements.txt)") from None
    started = False
    if not ray.is_initialized():
        if os.environ.get("RAY_ADDRESS"):
            ray.init(log_to_driver=True)
        else:
            ray.init(num_cpus=max(1, int(workers)), include_dashboard=False, log_to_driver=True)
        started = True
    try:
        task = ray.remote(num_cpus=1, max_retries=0)(fn)
        pending = [task.remote(job) for job in jobs]
        while pending:
            done, pending = ray.wait(pending, num_returns=1)
            yield ray.get(done[0])
    finally:
        if started:
            ray.shutdown()
