"""The one dispatcher of bench tasks: rows of curves 0 … n−1 here, in local
worker processes or on a dask.distributed scheduler.

A task (:data:`TASKS`) is a module with an ``init(*args)`` that sets up its
per-process state and a ``one(index) -> row`` that runs one curve; a dask
worker sets the state up once per process (:func:`_remote`), and the rows
come back in index order whatever the order they finish in.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from typing import Any

#: The benches that run here or on dask workers: task name -> (module, init, one).
TASKS: dict[str, tuple[str, str, str]] = {
    "fit-curve": ("rsolc.bench.fit_curve", "_init", "_one"),
    "diagnose": ("rsolc.bench.diagnose", "init", "one"),
}

#: The arguments each task's state was last set up with, in this process.
_INITIALISED: dict[str, tuple[Any, ...]] = {}


def _task(task: str) -> tuple[Callable[..., None], Callable[[int], dict[str, Any]]]:
    module, init, one = TASKS[task]
    mod = importlib.import_module(module)
    return getattr(mod, init), getattr(mod, one)


def _remote(index: int, args: tuple[Any, ...], task: str = "fit-curve") -> dict[str, Any]:
    """One curve on a dask worker: the task's state set up once per process."""
    init, one = _task(task)
    if _INITIALISED.get(task) != args:
        init(*args)
        _INITIALISED[task] = args
    return one(index)


def _on_dask(
    address: str,
    args: tuple[Any, ...],
    n: int,
    on_result: Callable[[dict[str, Any]], None] | None,
    task: str = "fit-curve",
) -> list[dict[str, Any]]:
    """Rows of curves 0 … n−1 run on a dask scheduler, in index order."""
    from distributed import Client, as_completed

    from rsolc.errors import InputError

    try:
        client = Client(address, timeout="10s")  # type: ignore[no-untyped-call]
    except (OSError, TimeoutError) as exc:
        raise InputError(f"cannot reach the dask scheduler at {address}: {exc}") from None
    done: dict[int, dict[str, Any]] = {}
    with client:
        futures = [client.submit(_remote, i, args, task, pure=False) for i in range(n)]
        for fut in as_completed(futures):  # type: ignore[no-untyped-call]
            row = fut.result()
            done[row["index"]] = row
            if on_result:
                on_result(row)
    return [done[i] for i in range(n)]


def run_rows(
    task: str,
    args: tuple[Any, ...],
    n: int,
    *,
    workers: int = 1,
    scheduler: str | None = None,
    on_result: Callable[[dict[str, Any]], None] | None = None,
) -> list[dict[str, Any]]:
    """Rows of curves 0 … n−1 of a bench task (:data:`TASKS`): here, in
    ``workers`` local processes, or on the dask.distributed ``scheduler``."""
    if scheduler is not None:
        return _on_dask(scheduler, args, n, on_result, task)
    init, one = _task(task)
    rows: list[dict[str, Any]] = []
    if workers <= 1:
        init(*args)
        for i in range(n):
            rows.append(one(i))
            if on_result:
                on_result(rows[-1])
        return rows
    with ProcessPoolExecutor(workers, initializer=init, initargs=args) as pool:
        for row in pool.map(one, range(n)):
            rows.append(row)
            if on_result:
                on_result(row)
    return rows
