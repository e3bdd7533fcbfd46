"""Running independent tasks: in this process, in local worker processes, or on Dask.

Every runner yields the results in the order of the tasks, whatever order
they finish in, so an output written from them is byte-identical however
the work was spread.  Randomness never depends on the runner: tasks carry
their own seeds (spawned per experiment or derived per variant).

A Dask runner connects to a ``distributed`` scheduler (``dask scheduler`` on
one machine, ``dask worker ADDRESS`` on each of the others, or a cluster
made by dask-jobqueue or Dask Kubernetes).  The work object is sent to every
worker once; at most a bounded number of tasks are in flight, so the results
waiting to be written in order stay few.
"""

from __future__ import annotations

import contextlib
import itertools
import warnings
from collections.abc import Callable, Iterable, Iterator
from typing import Any, Protocol, TypeVar

from collabassess.exception import CollabassessError, ParameterError, SchedulerError

__all__ = [
    "CONNECT_TIMEOUT_SECONDS",
    "SCHEMES",
    "DaskRunner",
    "LocalRunner",
    "Runner",
    "check_jobs",
    "connect_runner",
]

T = TypeVar("T")
R = TypeVar("R")

#: How long to wait for a Dask scheduler before giving up.
CONNECT_TIMEOUT_SECONDS = 5.0


class Runner(Protocol):
    """Something that maps a function over tasks and yields results in task order."""

    def map(self, work: Callable[[T], R], tasks: Iterable[T]) -> Iterator[R]:
        """``work(task)`` for each task, in task order."""
        ...

    def close(self) -> None:
        """Release workers or connections."""
        ...


def check_jobs(jobs: int) -> None:
    """Refuse fewer than one local process (the CLI's ``--jobs``).

    Examples
    --------
    >>> check_jobs(0)
    Traceback (most recent call last):
    ...
    collabassess.exception.ParameterError: jobs=0 must be at least 1
    """
    if jobs < 1:
        raise ParameterError(f"jobs={jobs} must be at least 1", parameter="jobs")


class LocalRunner:
    """In this process (``jobs`` = 1) or in ``jobs`` spawned worker processes."""

    def __init__(self, jobs: int = 1) -> None:
        check_jobs(jobs)
        self.jobs = jobs

    def map(self, work: Callable[[T], R], tasks: Iterable[T]) -> Iterator[R]:
        """``work(task)`` for each task, in task order."""
        if self.jobs == 1:
            for task in tasks:
                yield work(task)
            return
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor

        context = multiprocessing.get_context("spawn")
        with ProcessPoolExecutor(max_workers=self.jobs, mp_context=context) as pool:
            for outcome in pool.map(_apply, itertools.repeat(work), tasks):
                yield _delivered(outcome)

    def close(self) -> None:
        """Nothing to release."""


#: What a worker sends back: the result and the warnings raised meanwhile (text, category).
_Outcome = tuple[Any, list[tuple[str, type[Warning]]]]


def _apply(work: Callable[[Any], Any], task: Any) -> _Outcome:
    """``work(task)`` in a worker, with its warnings kept to be raised again by the caller.

    A warning printed in a worker process would bypass the caller's way of
    showing warnings (the command line's one-line ``warning: ...``); sent back,
    it is shown there, once per task that raised it.
    """
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")  # the caller's filters decide when it raises them again
        result = work(task)
    return result, [(str(w.message), w.category) for w in caught]


def _delivered(outcome: _Outcome) -> Any:
    """The worker's result, after raising its warnings again here."""
    result, raised = outcome
    for message, category in raised:
        warnings.warn(message, category, stacklevel=2)
    return result


class DaskRunner:
    """Tasks as Dask futures on a ``distributed`` cluster; results in task order.

    A scheduler lost during the run (it stopped, the network went) is a
    :class:`~collabassess.exception.SchedulerError`; an error raised by a
    task itself reaches the caller as it was raised.
    """

    def __init__(self, client: Any, address: str = "", in_flight_per_worker: int = 4) -> None:
        # distributed is untyped; the client is held as Any.
        self.client: Any = client
        self.address = address or str(getattr(client, "scheduler_address", "") or "")
        workers = max(len(client.scheduler_info().get("workers", {})), 1)
        self.window = max(in_flight_per_worker * workers, 2)

    def map(self, work: Callable[[T], R], tasks: Iterable[T]) -> Iterator[R]:
        """``work(task)`` on the cluster for each task, in task order."""
        try:
            [shared] = self.client.scatter([work], broadcast=True, hash=False)
            pending: list[Any] = []
            for task in tasks:
                pending.append(self.client.submit(_apply, shared, task, pure=False))
                if len(pending) >= self.window:
                    yield _delivered(pending.pop(0).result())
            while pending:
                yield _delivered(pending.pop(0).result())
        except CollabassessError:
            raise
        except Exception as exc:
            if not self._lost(exc):
                raise
            raise SchedulerError(
                f"lost the Dask scheduler at {self.address or 'the given address'} during the "
                f"run ({type(exc).__name__}: {exc}); nothing was written: restart the "
                "scheduler and its workers, then run again"
            ) from None

    def _lost(self, exc: BaseException) -> bool:
        """Whether ``exc`` means the cluster is gone, rather than an error of the task."""
        from concurrent.futures import CancelledError

        if isinstance(exc, CancelledError | TimeoutError):
            return True
        if type(exc).__module__.split(".")[0] == "distributed":
            return True
        return getattr(self.client, "status", "running") not in ("running", "connecting")

    def close(self) -> None:
        """Disconnect from the scheduler (the cluster keeps running)."""
        with contextlib.suppress(Exception):
            self.client.close()


def _dask() -> Any:
    """Dask's ``distributed`` package (untyped, so held as Any)."""
    try:
        import distributed
        import distributed.comm
        import distributed.security
    except ImportError:
        raise SchedulerError(
            "scheduler='ADDRESS' needs Dask's distributed package: "
            "pip install 'collabassess[dask]'",
            parameter="scheduler",
        ) from None
    return distributed


#: Address schemes a run can reach a scheduler by (no scheme means tcp).
SCHEMES = ("tcp", "tls")


def _scheme(address: str) -> str:
    scheme, sep, _ = address.partition("://")
    if not sep:
        return "tcp"
    if scheme not in SCHEMES:
        raise SchedulerError(
            f"scheduler={address!r}: the {scheme}:// transport is not supported; "
            "give a tcp://HOST:PORT address (or tls://HOST:PORT with Dask's TLS configuration)",
            parameter="scheduler",
        )
    return scheme


def _connection_args(address: str) -> dict[str, Any]:
    """The TLS context from Dask's configuration for a tls:// address; none for tcp."""
    if _scheme(address) == "tcp":
        return {}
    args: dict[str, Any] = _dask().security.Security().get_connection_args("client")
    if args.get("ssl_context") is None:
        raise SchedulerError(
            f"scheduler={address!r}: a tls:// scheduler needs the client's certificates in "
            "Dask's configuration: set distributed.comm.tls.ca-file, .client.cert and "
            ".client.key (e.g. DASK_DISTRIBUTED__COMM__TLS__CA_FILE=ca.pem)",
            parameter="scheduler",
        )
    return args


async def _identity(address: str, timeout: float, args: dict[str, Any]) -> Any:
    """What the server at ``address`` says it is (a Dask scheduler answers its identity)."""
    comm = await _dask().comm.connect(address, timeout=timeout, **args)
    try:
        await comm.write({"op": "identity", "reply": True})
        return await comm.read()
    finally:
        comm.abort()


def _probe(address: str, timeout: float) -> dict[str, Any]:
    """Check, within ``timeout`` seconds in all, that a Dask scheduler answers at ``address``.

    Dask's own client waits without a limit for a handshake that a server of
    another kind (an HTTP server, say) never sends, so the first exchange is
    made here, bounded; only then is the client made.  Returns the
    connection arguments (the TLS context) the client needs.
    """
    import asyncio

    args = _connection_args(address)
    start = "start one with `dask scheduler` (and `dask worker ADDRESS` on each machine)"
    try:
        identity = asyncio.run(asyncio.wait_for(_identity(address, timeout, args), timeout))
    except (OSError, TimeoutError) as exc:
        reason = str(exc) or "nothing answered as a Dask scheduler does"
        raise SchedulerError(
            f"cannot reach a Dask scheduler at {address} within {timeout:g} s ({reason}); {start}"
        ) from None
    except Exception as exc:  # a reply Dask cannot decode: whatever listens is not Dask
        raise SchedulerError(
            f"the server at {address} does not speak Dask's protocol ({type(exc).__name__}); "
            f"{start}"
        ) from None
    if not isinstance(identity, dict) or identity.get("type") != "Scheduler":
        raise SchedulerError(f"the server at {address} is not a Dask scheduler; {start}")
    return args


def connect_runner(scheduler: str | None, jobs: int = 1, timeout: float | None = None) -> Runner:
    """A Dask runner on the scheduler at ``scheduler``, else a local one with ``jobs``.

    ``scheduler`` is ``tcp://HOST:PORT`` (or ``HOST:PORT``), or ``tls://HOST:PORT``
    with the certificates in Dask's configuration; ``timeout`` defaults to
    :data:`CONNECT_TIMEOUT_SECONDS`.

    Raises
    ------
    SchedulerError
        Dask's ``distributed`` is not installed, the address's transport is
        not supported, or no Dask scheduler answers within ``timeout`` seconds.
    """
    if scheduler is None:
        return LocalRunner(jobs)
    dask = _dask()
    timeout = CONNECT_TIMEOUT_SECONDS if timeout is None else timeout
    _probe(scheduler, timeout)
    security = dask.security.Security() if _scheme(scheduler) == "tls" else None
    try:
        client = dask.Client(scheduler, timeout=timeout, set_as_default=False, security=security)
    except (OSError, TimeoutError, ValueError) as exc:
        raise SchedulerError(
            f"cannot connect to the Dask scheduler at {scheduler} within {timeout:g} s: {exc}"
        ) from None
    return DaskRunner(client, scheduler)
