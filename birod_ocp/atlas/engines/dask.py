"""dask: the same task function submitted to a Dask distributed cluster (`local`: a LocalCluster
of processes, one thread each; or any scheduler address). Without a time limit a Dask task is a
whole chain (worker.run_chain: a Dask task costs milliseconds, a warm point ~10 ms), with one a
point per task: a point past its limit is abandoned (recorded as `time_limit`) and the worker
running it is restarted by its nanny. Needs the optional extra `pip install ".[dask]"`."""
from __future__ import annotations

import asyncio
import logging
import time
from concurrent.futures import ThreadPoolExecutor

from ...threads import PINNED_ENV, pinned_env
from ..worker import run_chain, run_task
from .base import GRACE, Engine, timed_out

__all__ = ["ENGINE", "DaskEngine", "SchedulerUnavailable", "check_scheduler"]
log = logging.getLogger(__name__)


class SchedulerUnavailable(ConnectionError):
    """No Dask scheduler answered at the address within the timeout (or what answered is not one)."""


async def _identity(address: str, timeout: float):
    from distributed.comm import connect
    from distributed.security import Security

    comm = await connect(address, timeout=timeout, **Security().get_connection_args("client"))
    try:
        await comm.write({"op": "identity"})
        return await comm.read()
    finally:
        comm.abort()


def check_scheduler(address: str, timeout: float) -> None:
    """Raise SchedulerUnavailable unless a Dask scheduler at `address` answers its identity within
    `timeout` s (before anything is written; distributed's own client waits 30-60 s and meets an
    HTTP server's reply with a multi-EiB allocation). Needs distributed (an ImportError otherwise)."""
    try:
        import distributed  # noqa: F401
    except ImportError:
        raise ImportError("--dask needs the optional extra: pip install \".[dask]\" (dask[distributed])") from None
    try:
        with ThreadPoolExecutor(1) as pool:  # its own event loop, also under a running one (Jupyter)
            reply = pool.submit(asyncio.run, asyncio.wait_for(_identity(address, timeout), timeout)).result()
    except (asyncio.TimeoutError, TimeoutError):
        raise SchedulerUnavailable(f"no Dask scheduler answered at {address} within {timeout:g} s (--dask-timeout)") \
            from None
    except MemoryError:  # a length header read from a reply in another protocol
        raise SchedulerUnavailable(f"what answered at {address} is not a Dask scheduler (its reply is not Dask's "
                                   "protocol)") from None
    except Exception as exc:  # refused, unresolvable, closed mid-handshake, a protocol error
        raise SchedulerUnavailable(f"no Dask scheduler at {address}: {exc}") from None
    if not isinstance(reply, dict) or reply.get("type") != "Scheduler":
        raise SchedulerUnavailable(f"what answered at {address} is not a Dask scheduler (identity "
                                   f"{str(reply)[:80]!r})")


def _dask_task(job, task):
    return run_task(job, task)


def _dask_chain(job, tasks, chain):
    return run_chain(job, tasks, chain)


class DaskEngine(Engine):
    """address 'local' (a LocalCluster of `workers` processes, default 2, one thread each) or a
    scheduler address (tcp://host:8786, e.g. of a dask-jobqueue cluster)."""
    name = "dask"

    def __init__(self, address: str, workers: int = 0, time_limit=None, timeout: float = 10.0, chain: bool = True):
        try:
            import distributed  # noqa: F401
        except ImportError:
            raise ImportError("--dask needs the optional extra: pip install \".[dask]\" (dask[distributed])") from None
        self.address, self.n, self.time_limit, self.timeout = address, workers or 2, time_limit, timeout
        self.cluster = self.client = None
        self.futures = {}
        self.batch = not time_limit  # chains per task; a per-point limit needs a point per task
        self.chain = chain

    @classmethod
    def from_spec(cls, spec) -> "DaskEngine":
        return cls(spec.dask or "local", spec.workers, spec.time_limit, spec.dask_timeout, spec.chain)

    @classmethod
    def check(cls, spec) -> None:
        """A scheduler address must answer before anything is written (issue 32); `local` starts one."""
        if spec.dask and spec.dask != "local":
            check_scheduler(spec.dask, spec.dask_timeout)

    def start(self, job):
        from distributed import Client, LocalCluster

        if logging.getLogger().getEffectiveLevel() > logging.INFO:  # not -v: no scheduler chatter
            for name in ("distributed", "tornado"):
                logging.getLogger(name).setLevel(logging.WARNING)
        if self.address == "local":
            with pinned_env():
                self.cluster = LocalCluster(n_workers=self.n, threads_per_worker=1, processes=True,
                                            dashboard_address=None, env=dict(PINNED_ENV),
                                            silence_logs=logging.WARNING)
            self.client = Client(self.cluster)
        else:
            check_scheduler(self.address, self.timeout)
            try:
                self.client = Client(self.address, timeout=self.timeout)
            except Exception as exc:  # it answered the probe, then not the client
                raise SchedulerUnavailable(f"could not connect a client to {self.address}: {exc}") from None
        threads = max(1, sum(self.client.nthreads().values()))
        # without a time limit, two points per worker thread are in flight, so a worker never idles
        # while its result travels to the scheduler and back; with one, a point's clock starts at
        # its submission, so a point must not wait in a worker's queue behind another
        self.slots = threads if self.time_limit else 2 * threads  # points, or chains when batched
        self.workers = list(self.client.nthreads())
        self.job = self.client.scatter(job, broadcast=True)

    def submit(self, task):
        if isinstance(task, list):
            fut = self.client.submit(_dask_chain, self.job, task, self.chain, pure=False)
        else:
            fut = self.client.submit(_dask_task, self.job, task, pure=False)
        self.futures[fut.key] = (fut, task, time.monotonic())

    def wait(self, timeout=None):
        from distributed import wait as dwait

        if not self.futures:
            return []
        futs = [f for f, _, _ in self.futures.values()]
        t = timeout
        if self.time_limit:
            first = min(t0 for _, _, t0 in self.futures.values()) + self.time_limit + GRACE
            t = max(0.0, first - time.monotonic()) if t is None else max(0.0, min(t, first - time.monotonic()))
        try:
            dwait(futs, timeout=t, return_when="FIRST_COMPLETED")
        except Exception:  # distributed raises a TimeoutError subclass when nothing finished
            pass
        out = []
        now = time.monotonic()
        for key, (fut, task, t0) in list(self.futures.items()):
            if fut.done():
                del self.futures[key]
                try:
                    res = fut.result()
                    out += res if isinstance(task, list) else [res]
                except Exception as exc:
                    for t in task if isinstance(task, list) else [task]:
                        row = {"status": "error", "success": False, "method": None, "start": None,
                               "iterations": None, "max_residual": None, "solve_s": None, "worker": "dask",
                               "message": repr(exc), "_values": dict(t.values)}
                        out.append({"index": t.index, "rows": [row], "state": None, "built": 0, "worker": "dask"})
            elif self.time_limit and now >= t0 + self.time_limit + GRACE:
                del self.futures[key]
                where = [w for w, keys in self.client.processing().items() if key in keys]
                fut.cancel()
                if where:
                    try:
                        self.client.restart_workers(where)
                    except Exception as exc:  # older distributed, or a worker without nanny
                        log.warning("could not restart Dask worker %s: %s", where, exc)
                out.append(timed_out(task, self.time_limit, "abandoned; its Dask worker was restarted",
                                      where[0] if where else "dask"))
        return out

    def close(self):
        if self.client is not None:
            self.client.close()
        if self.cluster is not None:
            self.cluster.close()


ENGINE = DaskEngine
