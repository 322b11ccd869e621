"""Run independent simulation tasks in parallel: local processes or a Dask cluster.

``run_tasks(fn, tasks)`` maps a top-level (picklable) function over a list of task
mappings and returns the results in task order. By default it uses a
``ProcessPoolExecutor`` on all local cores with a tqdm progress bar on stderr; given
``scheduler_address`` (e.g. ``tcp://10.0.0.5:8786``, or a ``distributed.Client``) it
submits to that Dask cluster instead. Each task is computed by the same function
from the same inputs, so the results are identical either way.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from typing import Any

from tqdm import tqdm


def default_workers() -> int:
    """All local cores available to this process."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


def run_tasks(
    fn: Callable[[Any], Any],
    tasks: Sequence[Any],
    *,
    workers: int | None = None,
    scheduler_address: Any = None,
    progress: bool = True,
    desc: str = "sweep",
    sizes: Sequence[int] | None = None,
) -> list[Any]:
    """``[fn(t) for t in tasks]``, computed in parallel; results in task order.

    ``workers``: local processes (default: all cores; 1 runs in this process).
    ``scheduler_address``: a Dask scheduler address or a ``distributed.Client``;
    when given, ``workers`` is ignored. ``sizes``: the progress bar's units per task
    (e.g. simulations; default 1 each).
    """
    tasks = list(tasks)
    if workers is not None and (isinstance(workers, bool) or int(workers) != workers or workers < 1):
        raise ValueError(f"workers must be a positive integer, got {workers!r}")
    units = [1] * len(tasks) if sizes is None else [int(s) for s in sizes]
    if len(units) != len(tasks):
        raise ValueError(f"sizes has {len(units)} entries for {len(tasks)} tasks")
    bar = tqdm(total=sum(units), desc=desc, file=sys.stderr, disable=not progress or not tasks)
    try:
        if scheduler_address is not None:
            return _run_dask(fn, tasks, scheduler_address, bar, units)
        n = default_workers() if workers is None else int(workers)
        if n == 1 or len(tasks) <= 1:
            out = []
            for t, u in zip(tasks, units, strict=True):
                out.append(fn(t))
                bar.update(u)
            return out
        results: list[Any] = [None] * len(tasks)
        with ProcessPoolExecutor(max_workers=min(n, len(tasks))) as pool:
            futures = {pool.submit(fn, t): i for i, t in enumerate(tasks)}
            for fut in as_completed(futures):
                i = futures[fut]
                results[i] = fut.result()
                bar.update(units[i])
        return results
    finally:
        bar.close()


def _run_dask(fn: Callable[[Any], Any], tasks: list[Any], scheduler: Any, bar: tqdm, units: list[int]) -> list[Any]:
    from distributed import Client
    from distributed import as_completed as dask_as_completed

    client = scheduler if isinstance(scheduler, Client) else Client(scheduler)
    try:
        futures = client.map(fn, tasks, pure=False)
        index = {f.key: i for i, f in enumerate(futures)}
        results: list[Any] = [None] * len(tasks)
        for fut in dask_as_completed(futures):
            i = index[fut.key]
            results[i] = fut.result()
            bar.update(units[i])
        return results
    finally:
        if client is not scheduler:
            client.close()
