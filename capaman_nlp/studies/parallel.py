"""Where a sweep's blocks run: in this process, in local processes, or on a Dask cluster.

Blocks do not depend on where they run (each starts from the same base guess), so the three
give the same table. Local workers are forked and die with their parent; a Dask sweep gives
up, with its finished points journaled, when the cluster has had no worker for a while.
"""

from __future__ import annotations

import concurrent.futures as cf
import ctypes
import multiprocessing as mp
import os
import signal
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from ..exceptions import SolverError
from .executing import Executor
from .journal import count_done

PR_SET_PDEATHSIG = 1  # linux/prctl.h

#: ``run_block(study, indices, work, guess, on_point=..., executor=...)`` -> journal rows
BlockRunner = Callable[..., list[dict[str, Any]]]


def run_blocks(
    run_block: BlockRunner,
    s: dict[str, Any],
    blocks: list[list[int]],
    work: Path,
    guess: Any,
    workers: int,
    dask: Any,
    progress: Callable[[int, int], None] | None,
    worker_timeout: float,
    executor: Executor | None = None,
) -> list[list[dict[str, Any]]]:
    """The journal rows of every block, each run by ``run_block`` (a module-level function,
    so that pools and Dask can send it): on a Dask cluster, local processes or here.
    """
    n = len(s["points"])
    if dask is not None:
        client = dask
        if isinstance(dask, str):
            from distributed import Client

            client = Client(dask)
        futures = client.map(
            run_block,
            [s] * len(blocks),
            blocks,
            [str(work)] * len(blocks),
            [guess] * len(blocks),
            pure=False,
            executor=executor,
        )
        tick = (lambda: progress(count_done(work), n)) if progress else None
        results = gather_or_give_up(client, futures, worker_timeout, tick=tick)
    elif workers > 1:
        ctx = mp.get_context("fork" if "fork" in mp.get_all_start_methods() else "spawn")
        with cf.ProcessPoolExecutor(
            max_workers=workers, mp_context=ctx, initializer=die_with_parent
        ) as pool:
            futs = [
                pool.submit(run_block, s, blk, str(work), guess, executor=executor)
                for blk in blocks
            ]
            pending = set(futs)
            while pending:  # per point, from the journal the workers write
                _, pending = cf.wait(pending, timeout=0.25)
                if progress:
                    progress(count_done(work), n)
            results = [fu.result() for fu in futs]
    else:
        results = []
        on_point = (lambda: progress(count_done(work), n)) if progress else None
        for blk in blocks:
            results.append(
                run_block(s, blk, str(work), guess, on_point=on_point, executor=executor)
            )
    return results


def die_with_parent() -> None:
    """Pool initializer: on Linux, ask the kernel to end this worker when its parent dies
    (a killed ``sweep --workers 2`` left both workers running, still journaling).
    """
    # a forked worker inherits the CLI's handlers: SIGTERM must end it, Ctrl-C is the parent's
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if not sys.platform.startswith("linux"):
        return
    try:
        libc = ctypes.CDLL("libc.so.6", use_errno=True)
        libc.prctl(PR_SET_PDEATHSIG, signal.SIGTERM)
    except (OSError, AttributeError):  # pragma: no cover - exotic libc
        return
    if os.getppid() == 1:  # the parent died before we asked
        os._exit(1)


def gather_or_give_up(
    client: Any,
    futures: list[Any],
    worker_timeout: float,
    poll: float = 1.0,
    tick: Callable[[], None] | None = None,
) -> list[Any]:
    """``client.gather(futures)``, but raise :class:`SolverError` ("no_workers") once the
    cluster has had no worker for ``worker_timeout`` seconds while results are pending.
    """
    from distributed import wait

    alone_since: float | None = None
    while True:
        try:
            wait(futures, timeout=poll, return_when="ALL_COMPLETED")
            return list(client.gather(futures))
        except TimeoutError:  # not all finished within this poll
            pass
        if tick is not None:
            tick()
        workers = client.scheduler_info().get("workers", {})
        if workers:
            alone_since = None
        elif alone_since is None:
            alone_since = time.monotonic()
        elif time.monotonic() - alone_since > worker_timeout:
            raise SolverError(
                "no_workers",
                f"the Dask cluster has had no worker for {worker_timeout:g} s; "
                f"{sum(f.done() for f in futures)} of {len(futures)} blocks finished (journaled)",
            )
