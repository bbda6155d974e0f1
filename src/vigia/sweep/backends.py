"""Where a sweep's tasks run: local worker processes (joblib), a Ray cluster or a Dask cluster.

Every backend maps :func:`vigia.sweep.tasks.run_task` over the tasks and returns the results in
the tasks' order, so the table does not depend on the backend or the number of workers. Without an
address, Ray and Dask start a cluster of ``workers`` processes on this machine (bound to
localhost) and stop it afterwards; with one, they join that cluster and leave it running. Each
wait is bounded by ``task_timeout``: a backend that finishes no task for that long is an error.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from typing import Any

from vigia.errors import ConfigError, UnknownNameError, VigiaError
from vigia.extras import require
from vigia.sweep.tasks import Task, TaskResult, run_task

BACKENDS = ("local", "ray", "dask")
#: Seconds a backend may go without finishing a task before the sweep fails.
TASK_TIMEOUT = 3600.0

Progress = Callable[[int], None]


class SweepError(VigiaError):
    """A sweep that could not run: a cluster that cannot be reached, a task that failed."""


def run_tasks(tasks: Sequence[Task], *, backend: str = "local", address: str | None = None,
              workers: int = 1, progress: Progress | None = None,
              task_timeout: float = TASK_TIMEOUT) -> list[TaskResult]:
    """The results of ``tasks``, in their order, computed on ``backend``."""
    if backend not in BACKENDS:
        raise UnknownNameError("backend", backend, BACKENDS)
    if workers < 1:
        raise ConfigError(f"workers must be at least 1, got {workers}")
    if address is not None and backend == "local":
        raise ConfigError("an address is for a Ray or Dask cluster: give --backend ray or dask")
    done = progress or (lambda n: None)
    run = {"local": _local, "ray": _ray, "dask": _dask}[backend]
    return run(list(tasks), address, workers, done, task_timeout)


def _require(module: str) -> Any:
    return require("sweep", module)


def _local(tasks: list[Task], address: str | None, workers: int, done: Progress,
           timeout: float) -> list[TaskResult]:
    if workers == 1:
        found = []
        for task in tasks:
            found.append(run_task(task))
            done(1)
        return found
    joblib = _require("joblib")
    parallel = joblib.Parallel(n_jobs=workers, backend="loky", return_as="generator",
                               timeout=timeout)
    found = []
    for result in parallel(joblib.delayed(run_task)(t) for t in tasks):
        found.append(result)
        done(1)
    return found


def _ray(tasks: list[Task], address: str | None, workers: int, done: Progress,
         timeout: float) -> list[TaskResult]:
    if address is None or address.split(":")[0] in ("127.0.0.1", "localhost"):
        # a cluster on this machine talks over loopback only (Ray's way on macOS and Windows;
        # on Linux it binds every interface); read when ray is first imported
        os.environ.setdefault("RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER", "0")
    ray = _require("ray")
    started = not ray.is_initialized()
    if started:
        options: dict[str, Any] = {"include_dashboard": False, "log_to_driver": False,
                                   "logging_level": "ERROR"}
        if address is None:
            options |= {"num_cpus": workers, "_node_ip_address": "127.0.0.1"}
        try:
            ray.init(address=address, **options)
        except Exception as error:  # connection refused, a version mismatch ...
            raise SweepError(f"cannot start or join the Ray cluster "
                             f"{address or '(local)'}: {error}") from None
    try:
        remote = ray.remote(num_cpus=1)(run_task)
        refs = [remote.remote(t) for t in tasks]
        index = {ref: i for i, ref in enumerate(refs)}
        found: list[TaskResult | None] = [None] * len(tasks)
        pending = list(refs)
        while pending:
            ready, pending = ray.wait(pending, num_returns=1, timeout=timeout)
            if not ready:
                raise SweepError(f"the Ray cluster finished no task in {timeout:g} s")
            for ref in ready:
                found[index[ref]] = _get(ray.get, ref, tasks[index[ref]])
                done(1)
        return [r for r in found if r is not None]
    finally:
        if started:
            ray.shutdown()


def _dask(tasks: list[Task], address: str | None, workers: int, done: Progress,
          timeout: float) -> list[TaskResult]:
    distributed = _require("dask.distributed")
    cluster = None
    try:
        if address is None:
            cluster = distributed.LocalCluster(n_workers=workers, threads_per_worker=1,
                                               processes=True, host="127.0.0.1",
                                               dashboard_address=None)
            address = cluster.scheduler_address
        client = distributed.Client(address, timeout="30s")
    except Exception as error:  # refused, timed out ...
        if cluster is not None:
            cluster.close()
        raise SweepError(f"cannot start or join the Dask cluster {address}: {error}") from None
    try:
        futures = client.map(run_task, tasks, pure=False)
        position = {f.key: i for i, f in enumerate(futures)}
        found: list[TaskResult | None] = [None] * len(tasks)
        pending = list(futures)
        while pending:
            try:
                now = distributed.wait(pending, timeout=timeout, return_when="FIRST_COMPLETED")
            except TimeoutError:
                raise SweepError(f"the Dask cluster finished no task in {timeout:g} s") from None
            for future in now.done:
                i = position[future.key]
                found[i] = _get(future.result, None, tasks[i])
                done(1)
            pending = list(now.not_done)
        return [r for r in found if r is not None]
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def _get(fetch: Callable[..., TaskResult], ref: object, task: Task) -> TaskResult:
    """A remote task's result; its failure names the task (the cluster wraps the error)."""
    try:
        return fetch(ref) if ref is not None else fetch()
    except Exception as error:
        raise SweepError(f"task '{task.setting.label}' (seed {task.seed}) failed: "
                         f"{type(error).__name__}: {error}") from None
