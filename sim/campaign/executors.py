"""Run many independent tasks in warm worker processes, each task under a wall-clock limit.

A task that segfaults, aborts, hangs, raises or exits becomes that task's Outcome (status
crashed, wall_timeout or error), its worker is replaced, and every other result is kept. A shared
ProcessPoolExecutor cannot give this: one dead worker breaks the whole pool, `result(timeout=)`
leaves a hung task running, and `max_tasks_per_child` deadlocks on Python 3.11 (CPython gh-115634).

- LocalExecutor: `workers` warm processes from a forkserver. Each runs its `warm` function once
  (imports, compiled kernels, model files) before its first task, then runs task after task; a
  task's wall-clock limit starts when the task is handed over, never during the warm-up.
  `max_tasks_per_worker=1` gives a fresh process per task.
- DaskExecutor: the same tasks on a Dask distributed cluster (optional extra `dask`); each Dask
  task runs `run_isolated`, which gives the task its own subprocess with the same limit, so a
  crash or hang never takes a Dask worker down and the statuses are the same as locally.
Both yield Outcomes in completion order; callers sort by index.
"""

from __future__ import annotations

import copy
import faulthandler
import math
import multiprocessing as mp
import os
import pickle
import re
import signal
import socket
import struct
import subprocess
import sys
import tempfile
import time
import traceback
from dataclasses import dataclass
from multiprocessing.connection import wait
from typing import Any, Callable, Iterable, Iterator

from skyscout.sim.core.processes import python_child_argv

OUTCOME_DONE = "done"
OUTCOME_ERROR = "error"  # the task raised; error holds the traceback
OUTCOME_CRASHED = "crashed"  # the process died without a result (signal or exit code)
OUTCOME_WALL_TIMEOUT = "wall_timeout"  # killed after the wall-clock limit
LOG_TAIL_BYTES = 20_000  # of a task's stdout/stderr kept in its Outcome


@dataclass(frozen=True)
class Outcome:
    index: int
    status: str  # OUTCOME_*
    value: Any = None  # the task's return value when status is done
    error: str | None = None
    wall_time_s: float = 0.0
    log: str = ""  # the tail of what the task wrote to stdout/stderr (a crash's Python traceback too)
    cpu_time_s: float | None = None  # CPU time the task's process used (None when it died)


def default_workers() -> int:
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


def _describe_exit(code: int | None) -> str:
    if code is None:
        return "process did not exit"
    if code < 0:
        try:
            return f"killed by {signal.Signals(-code).name}"
        except ValueError:
            return f"killed by signal {-code}"
    return f"exited with code {code} without a result"


def _redirect_output(log_path: str) -> None:
    """Point fds 1 and 2 (and so faulthandler, which writes to fd 2) at log_path."""
    sys.stdout.flush()
    sys.stderr.flush()
    fd = os.open(log_path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
    os.dup2(fd, 1)
    os.dup2(fd, 2)
    os.close(fd)


def _run_one(fn: Callable[[Any], Any], arg: Any) -> tuple:
    """(status, value or traceback, CPU time [s]) of fn(arg) in this process."""
    cpu0 = time.process_time()
    try:
        return OUTCOME_DONE, fn(arg), time.process_time() - cpu0
    except BaseException:  # noqa: BLE001 - everything a task raises is its own failure
        return OUTCOME_ERROR, traceback.format_exc(), time.process_time() - cpu0


def _worker_main(conn, warm: tuple | None, warm_log: str) -> None:
    """A warm worker: run warm once, say ("ready",), then run each (fn, arg, log_path) it is sent
    and answer (status, value, cpu_s), until it is sent None or its parent goes away.

    Each task's stdout and stderr go to its own log_path; faulthandler writes the Python stack
    there on a segfault or abort, and on SIGUSR1 (where a hung task is stuck)."""
    _redirect_output(warm_log)
    faulthandler.enable(file=sys.stderr)
    faulthandler.register(signal.SIGUSR1, file=sys.stderr, all_threads=True)
    if warm is not None:
        status, value, _ = _run_one(warm[0], warm[1])
        if status != OUTCOME_DONE:
            conn.send(("warm_error", value))
            return
    conn.send(("ready",))
    while True:
        try:
            msg = conn.recv()
        except (EOFError, OSError):  # the parent is gone
            return
        if msg is None:
            return
        fn, arg, log_path = msg
        _redirect_output(log_path)
        status, value, cpu = _run_one(fn, arg)
        sys.stdout.flush()
        sys.stderr.flush()
        try:
            conn.send((status, value, cpu))
        except Exception:  # noqa: BLE001 - e.g. an unpicklable result
            conn.send((OUTCOME_ERROR, traceback.format_exc(), cpu))


def start_worker(ctx, warm: tuple | None, warm_log: str, name: str = "skyscout-worker") -> tuple[Any, Any]:
    """A warm worker (_worker_main) started from multiprocessing context ctx: (its process, this
    process's end of its pipe). The worker holds the pipe's only other end, so it ends when this
    process goes away, however that happens (it reads EOF); its output goes to warm_log, then to
    each task's log."""
    ours, theirs = ctx.Pipe(duplex=True)
    proc = ctx.Process(target=_worker_main, args=(theirs, warm, warm_log), name=name, daemon=True)
    proc.start()
    theirs.close()
    return proc, ours


_STARTING, _IDLE, _BUSY = "starting", "idle", "busy"
_END = object()  # no more tasks


@dataclass
class _Worker:
    proc: Any
    conn: Any
    since: float  # [s, monotonic] start of the warm-up, or of the task being run
    state: str = _STARTING
    index: int | None = None  # the task being run
    log_path: str = ""
    tasks_done: int = 0
    limit_s: float = math.inf  # the wall-clock limit of the task being run [s] (its share of wall_limit_s)

    def take_log(self) -> str:
        try:
            with open(self.log_path, "rb") as fh:
                fh.seek(0, os.SEEK_END)
                fh.seek(max(0, fh.tell() - LOG_TAIL_BYTES))
                text = fh.read().decode("utf-8", "replace")
            os.unlink(self.log_path)
        except OSError:
            return ""
        return text


def task_parts(task: tuple) -> tuple[int, Any, float]:
    """(index, arg, share) of a task given as (index, arg) or (index, arg, share). share: the task's
    wall-clock limit in multiples of the executor's wall_limit_s (1 when not given; the caller's
    to say, e.g. a task that does the work of n runs gets n)."""
    index, arg, *rest = task
    return index, arg, float(rest[0]) if rest else 1.0


class WorkerStartError(RuntimeError):
    """Workers die or fail in their warm-up: no task could run."""


class LocalExecutor:
    """`workers` warm processes, each killed (and replaced) when a task passes its wall-clock limit
    (wall_limit_s [s] times the task's share: task_parts).

    context: a multiprocessing start method without fork's inherited state ('forkserver', the
      default, or 'spawn'). preload: modules the forkserver imports once for every worker.
    warm: (fn, arg), a module-level function each worker runs once before its first task (not
      under the wall limit, under warm_limit_s [s]). max_tasks_per_worker: replace a worker after
      this many tasks (None: never; 1: a fresh process per task). A worker whose task raised is
      replaced too, so no task runs after another's failure in the same process."""

    START_FAILURES = 3  # warm-ups in a row that fail before run() gives up

    def __init__(self, workers: int | None = None, wall_limit_s: float = 600.0, context: str = "forkserver",
                 preload: tuple[str, ...] = (), warm: tuple | None = None, max_tasks_per_worker: int | None = None,
                 warm_limit_s: float = 900.0):
        if context not in ("forkserver", "spawn"):
            raise ValueError("context must be 'forkserver' or 'spawn' (fork copies the parent's threads and locks)")
        if max_tasks_per_worker is not None and max_tasks_per_worker < 1:
            raise ValueError("max_tasks_per_worker must be >= 1 or None")
        self.workers = workers or default_workers()
        self.wall_limit_s = wall_limit_s
        self.warm = warm
        self.max_tasks_per_worker = max_tasks_per_worker
        self.warm_limit_s = warm_limit_s  # the first compile of the numba kernels on a machine takes ~1 min
        self._ctx = mp.get_context(context)
        if context == "forkserver" and preload:
            self._ctx.set_forkserver_preload(list(preload))

    def with_warm(self, warm: tuple | None) -> "LocalExecutor":
        """This executor with another warm-up (fn, arg) for its workers."""
        other = copy.copy(self)
        other.warm = warm
        return other

    def describe(self) -> str:
        if self.max_tasks_per_worker == 1:
            return f"local, {self.workers} worker(s), a process per run"
        return f"local, {self.workers} warm worker(s)"

    def run(self, fn: Callable[[Any], Any], tasks: Iterable[tuple]) -> Iterator[Outcome]:
        """Yield one Outcome per (index, arg) or (index, arg, share) task (task_parts) as each
        finishes. fn must be importable (a module-level function) so a worker can find it. tasks is
        read lazily, as workers free up. Raises WorkerStartError when START_FAILURES warm-ups in a row fail."""
        pending = iter(tasks)
        head = next(pending, _END)  # the next task, read ahead: no worker is started for nothing
        pool: list[_Worker] = []
        failed_starts = 0
        with tempfile.TemporaryDirectory(prefix="skyscout-logs-") as log_dir:
            try:
                while True:
                    while head is not _END and len(pool) < self.workers:
                        pool.append(self._start(log_dir))
                    for w in pool:
                        if head is not _END and w.state == _IDLE:
                            self._hand(w, fn, head, log_dir)
                            head = next(pending, _END)
                    if head is _END:
                        for w in [w for w in pool if w.state != _BUSY]:
                            self._retire(w)
                            pool.remove(w)
                    if not pool:
                        return
                    for outcome, worker, started_ok in self._collect(pool):
                        if worker is not None:  # ended: replaced on the next pass while tasks remain
                            pool.remove(worker)
                        if started_ok is False:
                            failed_starts += 1
                            if failed_starts >= self.START_FAILURES:
                                raise WorkerStartError(f"{failed_starts} workers in a row failed their warm-up:\n"
                                                       f"{outcome}")
                        elif started_ok:
                            failed_starts = 0
                        if isinstance(outcome, Outcome):
                            yield outcome
            finally:
                for w in pool:  # interrupted (Ctrl-C, generator closed): leave no orphans
                    _kill(w.proc)
                    w.conn.close()

    def _start(self, log_dir: str) -> _Worker:
        warm_log = os.path.join(log_dir, f"warm_{time.monotonic_ns()}.log")
        proc, ours = start_worker(self._ctx, self.warm, warm_log)
        return _Worker(proc, ours, time.monotonic(), log_path=warm_log)

    def _hand(self, w: _Worker, fn, task: tuple, log_dir: str) -> None:
        index, arg, share = task_parts(task)
        w.log_path = os.path.join(log_dir, f"task_{index}.log")
        w.index, w.state, w.since = index, _BUSY, time.monotonic()
        w.limit_s = self.wall_limit_s * share
        try:
            w.conn.send((fn, arg, w.log_path))
        except (OSError, EOFError):
            pass  # the worker died meanwhile: its sentinel says so on the next wait

    def _retire(self, w: _Worker) -> None:
        """Ask an idle worker to leave; kill it if it does not."""
        try:
            w.conn.send(None)
        except (OSError, EOFError):
            pass
        w.proc.join(timeout=5.0)
        _kill(w.proc)
        w.conn.close()
        if w.state == _STARTING:
            w.take_log()

    def _collect(self, pool: list[_Worker]) -> Iterator[tuple[Outcome | str | None, _Worker | None, bool | None]]:
        """Wait for a message, a death or a deadline; yield (outcome or warm-up error text,
        the worker if it has ended, whether a warm-up succeeded (True/False) or None)."""
        now = time.monotonic()
        limits = {_BUSY: lambda w: w.limit_s, _STARTING: lambda w: self.warm_limit_s}
        deadlines = [w.since + limits[w.state](w) for w in pool if w.state in limits]
        timeout = max(0.0, min(deadlines) - now) if deadlines else None
        handles = [w.conn for w in pool] + [w.proc.sentinel for w in pool]
        ready = set(wait(handles, timeout=timeout))
        for w in list(pool):
            if w.state == _IDLE and w.proc.sentinel not in ready:
                continue
            msg = None
            if w.conn in ready or w.proc.sentinel in ready:
                msg = _receive(w.conn)
            now = time.monotonic()
            if w.state == _STARTING:
                if msg is not None and msg[0] == "ready":
                    w.state = _IDLE
                    w.take_log()  # what the warm-up printed (a compile notice) is nobody's run log
                    yield None, None, True
                elif msg is not None or w.proc.sentinel in ready or now - w.since >= self.warm_limit_s:
                    why = msg[1] if msg is not None and msg[0] == "warm_error" else (
                        f"worker {_describe_exit(w.proc.exitcode)} in its warm-up"
                        if w.proc.sentinel in ready else f"warm-up longer than {self.warm_limit_s:g} s")
                    _kill(w.proc)
                    w.conn.close()
                    log = w.take_log()
                    yield f"{why}\n{log}", w, False
            elif w.state == _IDLE:  # died between tasks: nothing lost
                _kill(w.proc)
                w.conn.close()
                yield None, w, None
            elif msg is not None:
                status, value, cpu = msg
                w.tasks_done += 1
                index, wall = w.index, now - w.since
                log = w.take_log()
                w.state, w.index = _IDLE, None
                ended = (status != OUTCOME_DONE or w.proc.sentinel in ready  # died right after answering
                         or (self.max_tasks_per_worker is not None and w.tasks_done >= self.max_tasks_per_worker))
                if ended:  # after a failure a fresh worker flies the next task
                    self._retire(w)
                if status == OUTCOME_DONE:
                    out = Outcome(index, OUTCOME_DONE, value=value, wall_time_s=wall, log=log, cpu_time_s=cpu)
                else:
                    out = Outcome(index, OUTCOME_ERROR, error=value, wall_time_s=wall, log=log, cpu_time_s=cpu)
                yield out, (w if ended else None), None
            elif w.proc.sentinel in ready:
                w.proc.join(timeout=10.0)
                w.conn.close()
                yield Outcome(w.index, OUTCOME_CRASHED, error=_describe_exit(w.proc.exitcode),
                              wall_time_s=now - w.since, log=w.take_log()), w, None
            elif now - w.since >= w.limit_s:
                _dump_stack(w.proc)
                _kill(w.proc)
                w.conn.close()
                yield Outcome(w.index, OUTCOME_WALL_TIMEOUT,
                              error=f"killed after the wall-clock limit of {w.limit_s:g} s",
                              wall_time_s=now - w.since, log=w.take_log()), w, None


def _receive(conn) -> tuple | None:
    """The next message on conn if one is waiting, else None (also when the other end died,
    or sent half a message)."""
    try:
        if conn.poll():
            return conn.recv()
    except (EOFError, OSError, pickle.UnpicklingError):
        return None
    except Exception:  # noqa: BLE001 - a result that cannot be unpickled here
        return (OUTCOME_ERROR, traceback.format_exc(), None)
    return None


def _dump_stack(proc, wait_s: float = 0.2) -> None:
    """Ask a hung child for its Python stack (faulthandler on SIGUSR1) before it is killed."""
    try:
        os.kill(proc.pid, signal.SIGUSR1)
    except (OSError, TypeError):
        return
    proc.join(timeout=wait_s)


def _kill(proc) -> None:
    if proc.is_alive():
        proc.kill()
    proc.join(timeout=10.0)


# ----- a task in its own subprocess (what a Dask task runs) -------------------------------------
_CHILD_CODE = "from skyscout.sim.campaign.executors import _subprocess_main; _subprocess_main()"


def run_isolated(fn: Callable[[Any], Any], arg: Any, index: int, wall_limit_s: float) -> Outcome:
    """Run fn(arg) in a fresh Python subprocess with a wall-clock limit.

    Usable inside daemonic processes (Dask workers), which may not start multiprocessing
    children. The child gets this process's sys.path (sim.core.processes: absolute, without the
    current folder, and -P), so fn resolves as it does here and a `skyscout/` or `sim/` folder
    in the worker's current folder cannot run instead of the package."""
    payload = pickle.dumps((fn, arg))
    start = time.monotonic()
    proc = subprocess.Popen(python_child_argv(_CHILD_CODE), stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE)
    try:
        out, err = proc.communicate(payload, timeout=wall_limit_s)
    except subprocess.TimeoutExpired:
        proc.kill()
        _, err = proc.communicate()
        return Outcome(index, OUTCOME_WALL_TIMEOUT, error=f"killed after the wall-clock limit of {wall_limit_s:g} s",
                       wall_time_s=time.monotonic() - start, log=err[-LOG_TAIL_BYTES:].decode("utf-8", "replace"))
    wall = time.monotonic() - start
    log = err[-LOG_TAIL_BYTES:].decode("utf-8", "replace")
    if proc.returncode == 0 and out:
        try:
            status, value, cpu = pickle.loads(out)
        except Exception:  # noqa: BLE001 - a truncated result is a crash of the child
            status, value, cpu = None, None, None
        if status == OUTCOME_DONE:
            return Outcome(index, OUTCOME_DONE, value=value, wall_time_s=wall, log=log, cpu_time_s=cpu)
        if status == OUTCOME_ERROR:
            return Outcome(index, OUTCOME_ERROR, error=value, wall_time_s=wall, log=log, cpu_time_s=cpu)
    return Outcome(index, OUTCOME_CRASHED, error=_describe_exit(proc.returncode), wall_time_s=wall, log=log)


def _subprocess_main() -> None:
    stdin = sys.stdin.buffer
    out = sys.stdout.buffer
    sys.stdout = sys.stderr  # anything the task prints must not corrupt the result stream
    try:
        fn, arg = pickle.load(stdin)
        msg = (OUTCOME_DONE, fn(arg), time.process_time())
        data = pickle.dumps(msg)
    except BaseException:  # noqa: BLE001
        data = pickle.dumps((OUTCOME_ERROR, traceback.format_exc(), time.process_time()))
    out.write(data)
    out.flush()


class SchedulerError(RuntimeError):
    """A --scheduler address that is not a reachable Dask scheduler: the reason, one line."""


SCHEDULER_TIMEOUT_S = 10.0  # to connect to a scheduler and hear its handshake (Client's own timeout too)
_HANDSHAKE_MAX_BYTES = 1 << 20  # a Dask handshake is ~100 bytes; a larger first frame is not Dask's


def parse_scheduler_address(address: str) -> tuple[str, int]:
    """(host, port) of 'tcp://HOST:PORT' (HOST a name, an IPv4 or a [IPv6] address); SchedulerError
    for anything else."""
    m = re.fullmatch(r"tcp://(\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9._-]+):([0-9]{1,5})", address)
    if m is None:
        raise SchedulerError("expected tcp://HOST:PORT, the address of a Dask scheduler")
    port = int(m[2])
    if len(m[1]) > 253:
        raise SchedulerError("the host name is longer than 253 characters")
    if not 1 <= port <= 65535:
        raise SchedulerError("the port must be 1..65535")
    return m[1].strip("[]"), port


def probe_scheduler(address: str, timeout_s: float | None = None) -> None:
    """Check that a Dask scheduler answers at address before Dask's Client talks to it:
    SchedulerError for a bad address, nothing listening, no answer within timeout_s, or an
    answer that is not a Dask handshake (a Dask peer sends its handshake first: an 8-byte
    length, then msgpack frames naming 'pickle-protocol'). Dask's Client would read any 8 bytes
    as that length, so another service's answer became a multi-exabyte allocation."""
    host, port = parse_scheduler_address(address)
    timeout_s = SCHEDULER_TIMEOUT_S if timeout_s is None else timeout_s
    deadline = time.monotonic() + timeout_s
    try:
        with socket.create_connection((host, port), timeout=timeout_s) as sock:
            head = _recv_exact(sock, 8, deadline)
            (n,) = struct.unpack("<Q", head)
            if not 0 < n <= _HANDSHAKE_MAX_BYTES:
                raise SchedulerError(f"the service at {host}:{port} is not a Dask scheduler (it answered {head!r})")
            body = _recv_exact(sock, n, deadline)
    except SchedulerError:
        raise
    except TimeoutError:
        raise SchedulerError(f"no Dask scheduler answered at {host}:{port} within {timeout_s:g} s") from None
    except OSError as exc:
        raise SchedulerError(f"cannot reach a Dask scheduler at {host}:{port}: {exc.strerror or exc}") from None
    if b"pickle-protocol" not in body:
        raise SchedulerError(f"the service at {host}:{port} is not a Dask scheduler (its first answer is not "
                             "a Dask handshake)")


def _recv_exact(sock, n: int, deadline: float) -> bytes:
    chunks, got = [], 0
    while got < n:
        left = deadline - time.monotonic()
        if left <= 0:
            raise TimeoutError
        sock.settimeout(left)
        chunk = sock.recv(min(n - got, 1 << 16))
        if not chunk:
            raise SchedulerError("the service closed the connection without a Dask handshake"
                                 + (f" (it answered {b''.join(chunks)[:16]!r})" if chunks else ""))
        chunks.append(chunk)
        got += len(chunk)
    return b"".join(chunks)


class DaskExecutor:
    """The same tasks on a Dask distributed scheduler (address 'tcp://HOST:PORT' or a Client)."""

    def __init__(self, address: Any, wall_limit_s: float = 600.0):
        if isinstance(address, str) and address.startswith("tcp://"):
            probe_scheduler(address)  # other schemes (inproc://, a test's own cluster) go to Dask as they are
        try:
            from distributed import Client  # heavy (dask.distributed 0.54 s): imported only where it is used
        except ImportError as exc:
            raise SchedulerError("--scheduler needs Dask distributed: install the optional extra `dask` "
                                 "(pip install 'skyscout[dask]')") from exc
        self.wall_limit_s = wall_limit_s
        self._own_client = not isinstance(address, Client)
        self.client = Client(address, timeout=f"{SCHEDULER_TIMEOUT_S:g}s") if self._own_client else address
        self.address = getattr(self.client.scheduler, "address", str(address))

    def describe(self) -> str:
        n = len(self.client.scheduler_info().get("workers", {}))
        return f"dask at {self.address}, {n} worker(s), a subprocess per run"

    def run(self, fn: Callable[[Any], Any], tasks: Iterable[tuple]) -> Iterator[Outcome]:
        from distributed import as_completed  # heavy (dask.distributed 0.54 s): imported only where it is used

        futures = []
        index_of = {}
        for task in tasks:
            index, arg, share = task_parts(task)
            limit = self.wall_limit_s * share
            fut = self.client.submit(run_isolated, fn, arg, index, limit, pure=False,
                                     key=f"skyscout-run-{index}-{os.getpid()}-{time.monotonic_ns()}")
            futures.append(fut)
            index_of[fut.key] = index
        try:
            for fut in as_completed(futures):
                try:
                    yield fut.result()
                except Exception as exc:  # noqa: BLE001 - the worker itself was lost
                    yield Outcome(index_of[fut.key], OUTCOME_CRASHED, error=f"dask: {exc.__class__.__name__}: {exc}")
        finally:
            for fut in futures:
                fut.cancel()

    def close(self) -> None:
        if self._own_client:
            self.client.close()

