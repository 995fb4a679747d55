"""Batches of trips on a prepared :class:`~nfz.Airspace`: in this process, on local worker processes, or
on a Dask cluster (``dask[distributed]``, imported only when asked for).

Every tile the trips need is prepared first (on the workers when there are several, gathered back),
then the airspace is sent once per worker: as the initialiser's argument of each local process, or as
one Dask ``scatter(broadcast=True)`` whose in-memory copy every task on a worker shares.  A task plans a
chunk of trips and returns one :class:`~nfz.TripOutcome` per trip; a trip's failure is its outcome, never
an exception, and a chunk whose task fails as a whole (a worker lost) gives each of its trips the reason
``"error"``.
"""

from __future__ import annotations

import multiprocessing
import pickle
from collections.abc import Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from typing import TYPE_CHECKING, Any

from .errors import InvalidArgumentError

if TYPE_CHECKING:
    from .airspace import Airspace, TripOutcome

__all__ = ["iter_batch"]

#: The airspace a worker process received from its initialiser (one per process, set once).
_WORKER: dict[str, Any] = {}

Trip = tuple[Any, Any, Any]


def _init_worker(payload: bytes) -> None:
    _WORKER["airspace"] = pickle.loads(payload)


def _prepare_local(key: tuple[int, int, int]) -> Any:
    return _WORKER["airspace"]._prepare_tile(key)


def _prepare_dask(airspace: Airspace, key: tuple[int, int, int]) -> Any:
    return airspace._prepare_tile(key)


def _run_local(trips: Sequence[Trip]) -> list[Any]:
    return _run_dask(_WORKER["airspace"], trips)


def _run_dask(airspace: Airspace, trips: Sequence[Trip]) -> list[Any]:
    """The outcomes packed for the trip home (without frames and zones: the caller has them)."""
    from .airspace import iter_outcomes

    return [airspace._pack(o) for o in iter_outcomes(airspace, trips)]


def _lost(trips: Sequence[Trip], err: BaseException) -> list[TripOutcome]:
    from .airspace import TripOutcome

    return [
        TripOutcome(i, None, None, None, "error", f"task failed: {type(err).__name__}: {err}")
        for i, _, _ in trips
    ]


def _chunks(trips: Sequence[Trip], workers: int, chunksize: int | None) -> list[Sequence[Trip]]:
    if chunksize is None:
        chunksize = max(1, min(200, -(-len(trips) // (4 * workers))))
    return [trips[k : k + chunksize] for k in range(0, len(trips), chunksize)]


def iter_batch(
    airspace: Airspace,
    trips: Sequence[Trip],
    /,
    *,
    workers: int = 1,
    scheduler: Any = None,
    chunksize: int | None = None,
) -> Iterator[TripOutcome]:
    """The outcomes of ``(id, start, goal)`` trips as their chunks finish (not in order).

    Parameters
    ----------
    airspace : Airspace
    trips : sequence of (id, start, goal)
    workers : int, default 1
        Local processes; 1 plans in this process.  Ignored with ``scheduler``.
    scheduler : str or distributed.Client, optional
        A Dask scheduler address or a client (its cluster's workers plan the trips).
    chunksize : int, optional
        Trips per task (default: about 4 tasks per worker, at most 200 trips).

    Raises
    ------
    InvalidArgumentError
        For a ``workers`` that is not a positive integer or a bad ``chunksize``.
    ImportError
        If ``scheduler`` is given without ``dask[distributed]`` installed.
    """
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise InvalidArgumentError(f"`workers` must be a positive integer, but found {workers!r}.")
    if chunksize is not None and (
        isinstance(chunksize, bool) or not isinstance(chunksize, int) or chunksize < 1
    ):
        raise InvalidArgumentError(f"`chunksize` must be a positive integer, but found {chunksize!r}.")
    trips = list(trips)
    if not trips:
        return
    missing = airspace.missing([(a, b) for _, a, b in trips])
    if scheduler is not None:
        yield from _iter_dask(airspace, trips, scheduler, chunksize, missing)
        return
    if workers == 1:
        from .airspace import iter_outcomes

        airspace.prepare([(a, b) for _, a, b in trips])
        yield from iter_outcomes(airspace, trips)
        return
    ctx = multiprocessing.get_context("spawn")  # no fork of a threaded parent (pyproj, BLAS)
    if len(missing) == 1:
        airspace.tile(missing[0])
    elif missing:  # the tiles are prepared on the workers, gathered here, then shipped whole
        payload = pickle.dumps(airspace, protocol=pickle.HIGHEST_PROTOCOL)
        n = min(workers, len(missing))
        with ProcessPoolExecutor(n, mp_context=ctx, initializer=_init_worker, initargs=(payload,)) as pool:
            for tile in pool.map(_prepare_local, missing):
                airspace._adopt(tile)
    payload = pickle.dumps(airspace, protocol=pickle.HIGHEST_PROTOCOL)
    chunks = _chunks(trips, workers, chunksize)
    with ProcessPoolExecutor(workers, mp_context=ctx, initializer=_init_worker, initargs=(payload,)) as pool:
        pending: dict[Future[list[TripOutcome]], Sequence[Trip]] = {
            pool.submit(_run_local, c): c for c in chunks
        }
        while pending:
            done, _ = wait(pending, return_when=FIRST_COMPLETED)
            for fut in done:
                chunk = pending.pop(fut)
                try:
                    packed = fut.result()
                except Exception as err:  # a lost worker: its trips are recorded, the rest go on
                    yield from _lost(chunk, err)
                else:
                    yield from (airspace._unpack(p) for p in packed)


def _iter_dask(
    airspace: Airspace,
    trips: Sequence[Trip],
    scheduler: Any,
    chunksize: int | None,
    missing: Sequence[tuple[int, int, int]],
) -> Iterator[TripOutcome]:
    try:
        from distributed import Client, as_completed
    except ImportError as err:  # pragma: no cover - dask is a dev dependency
        raise ImportError(
            "planning on a Dask cluster needs dask[distributed]: pip install 'pavnav[evaluation]'"
        ) from err
    own = not isinstance(scheduler, Client)
    if own and not isinstance(scheduler, str):
        raise InvalidArgumentError(
            f"`scheduler` must be an address such as 'tcp://127.0.0.1:8786' or a distributed.Client, "
            f"but found {scheduler!r}."
        )
    client = Client(scheduler) if own else scheduler
    try:
        n = max(1, len(client.scheduler_info().get("workers", {})))
        if missing:  # the tiles are prepared on the workers, gathered here, then shipped whole
            bare = client.scatter(airspace, broadcast=True, hash=False)
            futures = [client.submit(_prepare_dask, bare, key, pure=False) for key in missing]
            for tile in client.gather(futures):
                airspace._adopt(tile)
            del bare, futures
        shipped = client.scatter(airspace, broadcast=True, hash=False)
        chunks = _chunks(trips, n, chunksize)
        futures = [client.submit(_run_dask, shipped, c, pure=False) for c in chunks]
        which = {f.key: c for f, c in zip(futures, chunks, strict=True)}
        for fut in as_completed(futures):
            try:
                packed = fut.result()
            except Exception as err:
                yield from _lost(which[fut.key], err)
            else:
                yield from (airspace._unpack(p) for p in packed)
    finally:
        if own:
            client.close()
