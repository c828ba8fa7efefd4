"""A Rerun recording written by a process of its own: the `--rrd` of `fly`, `replay` and `plan`.

Recording costs a command ~0.25 s to import Rerun and pyarrow and ~25 ms to log a 150 s flight,
almost all of it Python. The writer process does that work on another core: it starts when the
command starts, imports Rerun and builds the default blueprints while the command loads, plans
and flies, then logs while the command writes its other outputs. The command's own thread only
hands the data over (pickled through a pipe, ~3 MB and ~5 ms for a 150 s flight) and waits for
the reply before it finishes.

If the writer cannot be started or dies, the command logs the recording itself (slower, same
file). Errors come back as RecordingError, one line, with the other outputs already written.

Protocol (stdin/stdout of `python -m sim.recorder`, pickles): requests (job name, kwargs) or
None to stop; replies ("ok", path) or ("error", reason).
"""

from __future__ import annotations

import os
import pickle
import signal
import subprocess
import sys
from pathlib import Path

# the sim.viz functions a writer runs
JOBS = ("log_flight_recording", "log_plan_recording")


class RecordingError(Exception):
    """A recording could not be written; the message is the reason."""


class RecordingWriter:
    """A writer process, started at construction; one recording at a time.

    with RecordingWriter() as w:   # as early as possible: its start-up overlaps the work
        ...                        # plan and fly
        w.submit("log_flight_recording", path=..., sc=..., traj=...)
        ...                        # write the other outputs
        path = w.wait()            # RecordingError if it could not be written
    """

    def __init__(self) -> None:
        env = dict(os.environ)
        root = str(Path(__file__).resolve().parent.parent)  # the folder holding the sim package
        env["PYTHONPATH"] = root + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
        try:
            self._proc: subprocess.Popen | None = subprocess.Popen(
                [sys.executable, "-m", "sim.recorder"], stdin=subprocess.PIPE, stdout=subprocess.PIPE, env=env)
        except OSError:
            self._proc = None
        self._job: tuple[str, dict, bool] | None = None
        self.in_process = False  # whether the last recording fell back to this process

    def submit(self, job: str, **kwargs) -> None:
        """Hand a recording over (job: one of JOBS, kwargs: its arguments); returns once sent."""
        if job not in JOBS:
            raise ValueError(f"unknown recording job {job!r} (expected one of {', '.join(JOBS)})")
        if self._job is not None:
            raise RuntimeError("RecordingWriter: wait() for the previous recording first")
        remote = False
        if self._proc is not None and self._proc.poll() is None:
            try:
                pickle.dump((job, kwargs), self._proc.stdin, protocol=pickle.HIGHEST_PROTOCOL)
                self._proc.stdin.flush()
                remote = True
            except (OSError, ValueError):  # the writer is gone (broken pipe): log here instead
                pass
        self._job = (job, kwargs, remote)

    def wait(self) -> Path:
        """The submitted recording's path once written; RecordingError with the reason if not."""
        if self._job is None:
            raise RuntimeError("RecordingWriter: nothing submitted")
        job, kwargs, remote = self._job
        self._job = None
        if remote:
            try:
                status, payload = pickle.load(self._proc.stdout)
            except (EOFError, OSError, pickle.UnpicklingError, ValueError):
                pass  # the writer died on it: log here instead
            else:
                if status == "ok":
                    self.in_process = False
                    return Path(payload)
                raise RecordingError(payload)
        self.in_process = True
        try:
            return Path(_run(job, kwargs))
        except Exception as exc:  # noqa: BLE001 - reported as one line, like the writer's reply
            raise RecordingError(_reason(exc)) from exc

    def close(self) -> None:
        """Stop the writer: end of its input makes it exit once idle (every recording it wrote is
        closed). Not waited for: its exit (~10 ms of unmapping) is no work of the command's; the
        process is reaped when a later writer starts."""
        proc, self._proc = self._proc, None
        if proc is None:
            return
        for f in (proc.stdin, proc.stdout):
            try:
                f.close()
            except OSError:
                pass
        _EXITING[:] = [p for p in _EXITING if p.poll() is None] + [proc]

    def __enter__(self) -> "RecordingWriter":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


_EXITING: list[subprocess.Popen] = []  # closed writers not yet reaped


def _run(job: str, kwargs: dict):
    from sim import viz

    return getattr(viz, job)(**kwargs)


def _reason(exc: Exception) -> str:
    if isinstance(exc, OSError) and exc.strerror:
        return f"{exc.strerror}" + (f": {exc.filename}" if exc.filename else "")
    return f"{type(exc).__name__}: {exc}"


def _serve(inp, out) -> None:
    """The writer's loop: warm up, then run requests until None or end of input."""
    try:
        # what unpickling a request needs (zones, plans, the trajectory: numpy only; the scene
        # stands in for the scenario, whose pydantic models would cost ~0.15 s more), then Rerun
        # and the blueprints (~0.4 s): all before the command hands anything over
        import planner.map  # noqa: F401
        import planner.path  # noqa: F401
        import sim.trajectory  # noqa: F401
        from sim import viz

        viz.warm_up()
    except Exception:  # noqa: BLE001 - every job will report the same problem
        pass
    while True:
        try:
            request = pickle.load(inp)
        except EOFError:
            return
        if request is None:
            return
        job, kwargs = request
        try:
            if job not in JOBS:
                raise ValueError(f"unknown recording job {job!r}")
            reply = ("ok", str(_run(job, kwargs)))
        except Exception as exc:  # noqa: BLE001 - sent back as the reason
            reply = ("error", _reason(exc))
        try:
            pickle.dump(reply, out, protocol=pickle.HIGHEST_PROTOCOL)
            out.flush()
        except OSError:  # the command is gone (interrupted): nobody to tell
            return


def main() -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the command's to handle; it closes our input
    try:
        os.nice(10)  # when the cores are contended, the command (plan, flight, outputs) goes first
    except (AttributeError, OSError):
        pass
    out = os.fdopen(os.dup(sys.stdout.fileno()), "wb")
    os.dup2(sys.stderr.fileno(), sys.stdout.fileno())  # stray prints go to stderr, not into the replies
    _serve(sys.stdin.buffer, out)
    out.close()
    sys.stderr.flush()
    os._exit(0)  # every recording is closed: skip the interpreter's and Rerun's teardown


if __name__ == "__main__":
    main()
