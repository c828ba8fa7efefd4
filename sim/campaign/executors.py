"""Run many independent tasks, each isolated in its own process with a wall-clock limit.

A task that segfaults, aborts, hangs or raises becomes that task's Outcome (status crashed,
wall_timeout or error) and every other result is kept. A shared ProcessPoolExecutor cannot give
this: one dead worker breaks the whole pool, `result(timeout=)` leaves a hung task running, and
`max_tasks_per_child` deadlocks on Python 3.11 (CPython gh-115634).

- LocalExecutor: one child process per task from a forkserver (the server imports the heavy
  modules once, so each child starts in milliseconds), at most `workers` at a time.
- DaskExecutor: the same tasks on a Dask distributed cluster (optional extra `dask`); each Dask
  task runs `run_isolated`, which gives the task its own subprocess with the same limit, so a
  crash or hang never takes a Dask worker down and the statuses are the same as locally.
Both yield Outcomes in completion order; callers sort by index.
"""

from __future__ import annotations

import faulthandler
import multiprocessing as mp
import os
import pickle
import signal
import subprocess
import sys
import tempfile
import time
import traceback
from collections import deque
from dataclasses import dataclass
from multiprocessing.connection import wait
from typing import Any, Callable, Iterable, Iterator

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


def _child_main(conn, fn: Callable[[Any], Any], arg: Any, log_path: str) -> None:
    """Entry point of one task's process: run fn(arg), send ("done", value) or ("error", tb).

    stdout and stderr go to log_path; faulthandler writes the Python stack there on a segfault."""
    fd = os.open(log_path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
    sys.stdout.flush()
    sys.stderr.flush()
    os.dup2(fd, 1)
    os.dup2(fd, 2)
    os.close(fd)
    faulthandler.enable(file=sys.stderr)
    faulthandler.register(signal.SIGUSR1, file=sys.stderr, all_threads=True)  # where a hung task is stuck
    try:
        try:
            msg = (OUTCOME_DONE, fn(arg), time.process_time())
        except BaseException:  # noqa: BLE001 - everything a task raises is its own failure
            msg = (OUTCOME_ERROR, traceback.format_exc(), time.process_time())
        try:
            conn.send(msg)
        except Exception:  # noqa: BLE001 - e.g. an unpicklable result
            conn.send((OUTCOME_ERROR, traceback.format_exc(), time.process_time()))
    finally:
        conn.close()


@dataclass
class _Running:
    index: int
    proc: Any
    conn: Any
    start: float
    log_path: str
    msg: tuple | None = None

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


class LocalExecutor:
    """A process per task, at most `workers` at once, each killed after wall_limit_s [s].

    context: a multiprocessing start method without fork's inherited state ('forkserver', the
      default, or 'spawn'). preload: modules the forkserver imports once for every child."""

    def __init__(self, workers: int | None = None, wall_limit_s: float = 600.0, context: str = "forkserver",
                 preload: tuple[str, ...] = ()):
        if context not in ("forkserver", "spawn"):
            raise ValueError("context must be 'forkserver' or 'spawn' (fork copies the parent's threads and locks)")
        self.workers = workers or default_workers()
        self.wall_limit_s = wall_limit_s
        self._ctx = mp.get_context(context)
        if context == "forkserver" and preload:
            self._ctx.set_forkserver_preload(list(preload))

    def describe(self) -> str:
        return f"local, {self.workers} worker(s), a process per run"

    def run(self, fn: Callable[[Any], Any], tasks: Iterable[tuple[int, Any]]) -> Iterator[Outcome]:
        """Yield one Outcome per (index, arg) task as each finishes. fn must be importable
        (a module-level function) so the child can find it."""
        pending = deque(tasks)
        running: dict[int, _Running] = {}
        with tempfile.TemporaryDirectory(prefix="skyscout-logs-") as log_dir:
            try:
                while pending or running:
                    while pending and len(running) < self.workers:
                        index, arg = pending.popleft()
                        running[index] = self._start(fn, index, arg, os.path.join(log_dir, f"task_{index}.log"))
                    yield from self._collect(running)
            finally:
                for r in running.values():  # interrupted (Ctrl-C, generator closed): leave no orphans
                    _kill(r.proc)
                    r.conn.close()

    def _start(self, fn, index: int, arg: Any, log_path: str) -> _Running:
        recv, send = self._ctx.Pipe(duplex=False)
        proc = self._ctx.Process(target=_child_main, args=(send, fn, arg, log_path), name=f"skyscout-task-{index}",
                                 daemon=True)
        proc.start()
        send.close()  # the child holds the only write end: EOF on recv means it is gone
        return _Running(index, proc, recv, time.monotonic(), log_path)

    def _collect(self, running: dict[int, _Running]) -> Iterator[Outcome]:
        now = time.monotonic()
        next_deadline = min(r.start + self.wall_limit_s for r in running.values())
        handles = [r.conn for r in running.values() if r.msg is None] + [r.proc.sentinel for r in running.values()]
        ready = set(wait(handles, timeout=max(0.0, next_deadline - now)))
        for index in list(running):
            r = running[index]
            if r.msg is None and r.conn in ready:
                try:
                    r.msg = r.conn.recv()
                except (EOFError, OSError):
                    r.msg = ("<eof>", None)
            exited = r.proc.sentinel in ready or (r.msg is not None and r.msg[0] != "<eof>")
            now = time.monotonic()
            if exited:
                if r.msg is None and r.conn.poll():
                    try:
                        r.msg = r.conn.recv()
                    except (EOFError, OSError):
                        r.msg = ("<eof>", None)
                r.proc.join(timeout=10.0)
                if r.proc.exitcode is None:  # sent its result but does not exit: end it
                    _kill(r.proc)
                wall = now - r.start
                r.conn.close()
                del running[index]
                log = r.take_log()
                if r.msg is not None and r.msg[0] == OUTCOME_DONE:
                    yield Outcome(index, OUTCOME_DONE, value=r.msg[1], wall_time_s=wall, log=log, cpu_time_s=r.msg[2])
                elif r.msg is not None and r.msg[0] == OUTCOME_ERROR:
                    yield Outcome(index, OUTCOME_ERROR, error=r.msg[1], wall_time_s=wall, log=log, cpu_time_s=r.msg[2])
                else:
                    yield Outcome(index, OUTCOME_CRASHED, error=_describe_exit(r.proc.exitcode), wall_time_s=wall,
                                  log=log)
            elif now - r.start >= self.wall_limit_s:
                _dump_stack(r.proc)
                _kill(r.proc)
                r.conn.close()
                del running[index]
                yield Outcome(index, OUTCOME_WALL_TIMEOUT, error=f"killed after the wall-clock limit of {self.wall_limit_s:g} s",
                              wall_time_s=now - r.start, log=r.take_log())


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
def run_isolated(fn: Callable[[Any], Any], arg: Any, index: int, wall_limit_s: float) -> Outcome:
    """Run fn(arg) in a fresh `python -m skyscout.sim.campaign.executors` subprocess with a wall-clock limit.

    Usable inside daemonic processes (Dask workers), which may not start multiprocessing
    children. The child gets this process's sys.path so fn resolves as it does here."""
    payload = pickle.dumps(list(sys.path)) + pickle.dumps((fn, arg))
    start = time.monotonic()
    proc = subprocess.Popen([sys.executable, "-X", "faulthandler", "-m", "skyscout.sim.campaign.executors"], stdin=subprocess.PIPE,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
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
    sys.path[:] = pickle.load(stdin)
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


class DaskExecutor:
    """The same tasks on a Dask distributed scheduler (address 'tcp://HOST:PORT' or a Client)."""

    def __init__(self, address: Any, wall_limit_s: float = 600.0):
        try:
            from distributed import Client  # heavy (dask.distributed 0.54 s): imported only where it is used
        except ImportError as exc:
            raise RuntimeError("--scheduler needs Dask distributed: install the optional extra `dask` "
                               "(pip install 'skyscout[dask]')") from exc
        self.wall_limit_s = wall_limit_s
        self._own_client = not isinstance(address, Client)
        self.client = Client(address, timeout="10s") if self._own_client else address
        self.address = getattr(self.client.scheduler, "address", str(address))

    def describe(self) -> str:
        n = len(self.client.scheduler_info().get("workers", {}))
        return f"dask at {self.address}, {n} worker(s), a subprocess per run"

    def run(self, fn: Callable[[Any], Any], tasks: Iterable[tuple[int, Any]]) -> Iterator[Outcome]:
        from distributed import as_completed  # heavy (dask.distributed 0.54 s): imported only where it is used

        futures = []
        index_of = {}
        for index, arg in tasks:
            fut = self.client.submit(run_isolated, fn, arg, index, self.wall_limit_s, pure=False,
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


if __name__ == "__main__":
    _subprocess_main()
