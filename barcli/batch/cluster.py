"""Where batches and portfolios run: an embedded Dask ``LocalCluster`` or an existing scheduler.

Every worker must run the client's barcli; :func:`connect` checks that before any task is
sent and raises :class:`ClusterError` naming the worker otherwise.
"""

from __future__ import annotations

import contextlib
import logging
import os
import uuid
from typing import Iterator, Optional

from ..errors import BarcliError

# attempts a task gets when the worker running it dies (killed, out of memory) before it is
# reported ``failed: worker lost``; the embedded cluster's setting (an existing scheduler has its own,
# distributed.scheduler.allowed-failures, 3 by default)
ALLOWED_FAILURES = 2
CONNECT_TIMEOUT_S = 10.0
WORKER_WAIT_S = 30.0
# on exit the embedded cluster's worker processes get this long (s) to stop by themselves before they
# are killed: by then every result the caller wanted is in hand (a portfolio's losers are not), so
# waiting for their running plans to notice the stop is wasted time (distributed's default is 4 s)
STOP_GRACE_S = 0.4


class ClusterError(BarcliError):
    """The cluster cannot be reached or its workers cannot run this barcli."""


def default_workers() -> int:
    """Worker processes of the embedded cluster by default: the cores this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not Linux
        return max(1, os.cpu_count() or 1)


def _quiet_logs(level: int) -> None:
    for name in ("distributed", "distributed.worker", "distributed.nanny", "distributed.scheduler",
                 "distributed.core", "distributed.comm", "distributed.client", "tornado"):
        logging.getLogger(name).setLevel(level)


@contextlib.contextmanager
def connect(workers: Optional[int] = None, scheduler: Optional[str] = None,
            log_level: int = logging.CRITICAL) -> Iterator["distributed.Client"]:  # noqa: F821
    """A Dask client on the cluster at ``scheduler``, or on a new LocalCluster of ``workers`` processes.

    The embedded cluster has one thread per worker (a plan is single-threaded CPU work) and no
    dashboard; it is shut down on exit. Worker versions are checked before the client is yielded.
    """
    import dask
    from distributed import Client, LocalCluster

    _quiet_logs(log_level)
    cluster = None
    stack = contextlib.ExitStack()
    try:
        if scheduler:
            _reachable(scheduler)
            try:
                client = Client(scheduler, timeout=f"{CONNECT_TIMEOUT_S}s", set_as_default=False)
            except Exception as e:  # noqa: BLE001 - OSError, TimeoutError, ValueError (bad address)
                raise ClusterError(f"cannot reach the Dask scheduler at {scheduler}: {e}", where="--scheduler") \
                    from None
        else:
            n = workers or default_workers()
            method = start_worker_processes()
            # the method stays set while the cluster lives: a nanny restarting a dead worker reads it again
            stack.enter_context(dask.config.set({"distributed.worker.multiprocessing-method": method}))
            # no dashboard reads the workers' statistical profiler, which samples the planning thread's stack
            # every 10 ms: 4-7 % of every plan's time on a worker (bench/batch.py)
            stack.enter_context(dask.config.set({"distributed.worker.profile.enabled": False}))
            with dask.config.set({"distributed.scheduler.allowed-failures": ALLOWED_FAILURES}):
                # dashboard on a free port: the default 8787 may be taken by another cluster
                cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=":0",
                                       silence_logs=log_level, host="127.0.0.1")
            client = Client(cluster, set_as_default=False)
    except ClusterError:
        stack.close()
        raise
    except Exception as e:  # noqa: BLE001 - the embedded cluster could not start
        stack.close()
        raise ClusterError(f"cannot start a local Dask cluster: {type(e).__name__}: {e}", where="--workers") from None
    try:
        check_workers(client, scheduler or "the local cluster")
        yield client
    finally:
        if cluster is not None:
            with contextlib.suppress(Exception):
                _stop_workers(cluster)
        with contextlib.suppress(Exception):
            client.close(timeout=5)
        if cluster is not None:
            with contextlib.suppress(Exception):
                cluster.close(timeout=10)
        stack.close()


def start_worker_processes() -> str:
    """Start, in the background, the fork server the embedded cluster's worker processes are forked from,
    with the planner's modules imported once there (not once per worker); returns the start method.

    Call it early (before loading a design) to overlap that import with the caller's own work. Where
    there is no fork server (not POSIX) or Dask is configured otherwise, Dask's own method is kept.
    """
    import multiprocessing

    import dask
    import distributed  # noqa: F401 - registers Dask's distributed.* settings

    method = dask.config.get("distributed.worker.multiprocessing-method")
    if method != "spawn" or "forkserver" not in multiprocessing.get_all_start_methods():
        return method
    from distributed.utils import get_mp_context

    from .tasks import WARM_MODULES

    with dask.config.set({"distributed.worker.multiprocessing-method": "forkserver"}):
        ctx = get_mp_context()  # Dask sets its own preload once; ours replaces it before the server starts
    ctx.set_forkserver_preload(["distributed", *WARM_MODULES])
    # what Dask sets before it spawns a worker (one BLAS thread, malloc trimming, a fixed hash seed) must be
    # in the server's environment: the workers are forked from it with the modules already loaded
    env = {k: os.environ.get(k, str(v)) for k, v in dask.config.get("distributed.nanny.pre-spawn-environ").items()
           if v is not None}
    env.setdefault("PYTHONHASHSEED", "6640")
    os.environ.update(env)
    from multiprocessing import forkserver

    forkserver.ensure_running()
    return "forkserver"


def _stop_workers(cluster) -> None:
    """Close the embedded cluster's nannies at once: each worker process has STOP_GRACE_S to exit, then is
    killed and joined (a nanny that is closing does not restart its worker)."""
    import asyncio

    async def close_all():
        await asyncio.gather(*(w.close(timeout=STOP_GRACE_S / 0.8) for w in list(cluster.workers.values())),
                             return_exceptions=True)

    cluster.sync(close_all)


def _reachable(address: str) -> None:
    """Fail in a moment, not after the connect timeout, when nothing listens at a tcp:// address."""
    import socket
    from urllib.parse import urlsplit

    if "://" not in address:
        address = "tcp://" + address
    u = urlsplit(address)
    if u.scheme != "tcp":
        return  # tls://, ws://, inproc://: let Dask connect
    try:
        port = u.port
    except ValueError:
        port = None
    if not u.hostname or port is None:
        raise ClusterError(f"not a scheduler address {address!r}; expected tcp://HOST:PORT", where="--scheduler")
    try:
        socket.create_connection((u.hostname, port), timeout=CONNECT_TIMEOUT_S).close()
    except OSError as e:
        raise ClusterError(f"cannot reach the Dask scheduler at {address}: {e.strerror or e}",
                           where="--scheduler") from None


def check_workers(client, where: str) -> dict[str, str]:
    """Wait for a worker, then require every worker's barcli version to equal the client's (and warm it up)."""
    from .. import __version__
    from .tasks import warm_up

    try:
        client.wait_for_workers(1, timeout=WORKER_WAIT_S)
    except Exception:  # noqa: BLE001 - TimeoutError
        raise ClusterError(f"no Dask worker joined {where} within {WORKER_WAIT_S:.0f} s "
                           "(start some: dask worker ADDRESS --nthreads 1)", where="--scheduler") from None
    versions = client.run(warm_up, on_error="return")
    for address, v in sorted(versions.items()):
        if isinstance(v, BaseException):
            raise ClusterError(f"worker {address} cannot run barcli ({type(v).__name__}: {v}); install barcli "
                               f"{__version__} in every worker's environment", where=where)
        if v != __version__:
            raise ClusterError(f"worker {address} runs barcli {v}, this client barcli {__version__}; install the "
                               "same barcli on every worker", where=where)
    return versions


def new_stop_event(client):
    """A cluster-wide stop flag for the running plans (they poll it through ``should_stop``)."""
    from distributed import Event

    return Event(f"barcli-stop-{uuid.uuid4().hex}", client=client)


def worker_count(client) -> int:
    """Threads that can run plans right now."""
    try:
        return max(1, sum(client.nthreads().values()))
    except Exception:  # noqa: BLE001
        return 1
