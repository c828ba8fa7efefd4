"""A Rerun recording written by a process of its own: the `--rrd` of `fly`, `replay` and `plan`.

Recording costs a command ~0.25 s to import Rerun and pyarrow and ~25 ms to log a 150 s flight,
almost all of it Python. The writer process does that work on another core: it starts when the
command starts, imports Rerun and builds the default blueprints while the command loads, plans
and flies, then logs while the command writes its other outputs. The command's own thread only
pickles the data (~3 MB and ~4 ms for a 150 s flight; a sender thread writes it to the pipe)
and waits for the reply before it finishes.

Whenever the writer cannot do a job (it cannot start, dies, takes longer than timeout_s to
warm up and take the data, does not answer within reply_timeout_s once it has it, answers
garbage, or the data cannot be pickled), it is killed, its temporary file removed, and the
command logs the recording itself: slower, the same file. Errors of the recording itself (an
unwritable place, a full disk) come back as RecordingError, one line.

The writer dies with the command: on Linux the kernel sends it SIGTERM when the command's
process ends (PR_SET_PDEATHSIG), elsewhere (and as a second guard) a thread of the writer
notices that its parent changed; either way it removes the temporary file of the recording it
was writing and exits. A command killed with SIGKILL leaves neither a writer nor a temporary
file behind.

Protocol: frames of MAGIC, an 8-byte big-endian length and a pickle, on the writer's stdin
(requests: (job id, job name, kwargs), or None to stop) and stdout (first (0, "ready", None)
once warmed up, then replies: (job id, "ok", path) or (job id, "error", reason)). The writer's
own prints go to stderr.
"""

from __future__ import annotations

import ctypes
import os
import pickle
import signal
import struct
import subprocess
import sys
import threading
import time
from contextlib import nullcontext
from pathlib import Path

from skyscout.sim.core.processes import python_child_argv
from skyscout.sim.viz import recording as viz
from skyscout.sim.viz.recording import temporary_path

# the sim.viz.recording functions a writer runs
JOBS = ("log_flight_recording", "log_plan_recording")
MAGIC = b"SKYREC1\n"
_HEADER = struct.Struct(">Q")
DEFAULT_TIMEOUT_S = 120.0  # for the writer to warm up (import Rerun: ~0.4 s) and take the data
REPLY_TIMEOUT_S = 5.0  # once it has the data: logging a 150 s flight takes ~0.03 s
REPLY_S_PER_BYTE = 1.0 / 10e6  # and 1 s more per 10 MB handed over (a 150 s flight is ~3 MB)
PARENT_POLL_S = 0.2  # how often the writer checks that its parent is still there


class RecordingError(Exception):
    """A recording could not be written; the message is the reason."""


class _ProtocolError(Exception):
    """The writer's reply is not a frame of ours (stray output on its stdout, a truncated frame)."""


def _write_frame(f, payload: bytes) -> None:
    f.write(MAGIC + _HEADER.pack(len(payload)) + payload)
    f.flush()


def _read_exact(f, n: int) -> bytes:
    data = f.read(n)
    if data is None or len(data) != n:
        raise EOFError(f"end of stream after {0 if data is None else len(data)} of {n} bytes")
    return data


def _read_frame(f) -> bytes:
    head = f.read(len(MAGIC))
    if not head:
        raise EOFError("end of stream")
    if head != MAGIC:
        raise _ProtocolError(f"not a frame (starts {head!r})")
    (n,) = _HEADER.unpack(_read_exact(f, _HEADER.size))
    return _read_exact(f, n)


class RecordingWriter:
    """A writer process, started at construction; one recording at a time.

    with RecordingWriter() as w:   # as early as possible: its start-up overlaps the work
        ...                        # plan and fly
        w.submit("log_flight_recording", path=..., sc=..., traj=...)
        ...                        # write the other outputs
        path = w.wait()            # RecordingError if it could not be written

    Leaving the with-block on an exception (Ctrl-C) with a job pending stops the writer and
    removes its temporary file: an interrupted command leaves no recording behind.
    """

    def __init__(self, timeout_s: float = DEFAULT_TIMEOUT_S, reply_timeout_s: float = REPLY_TIMEOUT_S) -> None:
        self.timeout_s = float(timeout_s)
        self.reply_timeout_s = float(reply_timeout_s)
        self._proc: subprocess.Popen | None = None
        self._job: dict | None = None
        self._next_id = 0
        self._ready = False  # whether the writer said it is warm
        self.in_process = False  # whether the last recording fell back to this process
        _reap()
        # the child imports this very package whatever its current folder (sim.core.processes)
        # and is told our pid, so it can tell when we are gone
        argv = python_child_argv("from skyscout.sim.viz.writer import main; main()", str(os.getpid()))
        kwargs = {"process_group": 0} if os.name == "posix" else {
            "creationflags": getattr(subprocess, "CREATE_NEW_PROCESS_GROUP", 0)}  # Ctrl-C is ours to handle
        try:
            self._proc = subprocess.Popen(argv, stdin=subprocess.PIPE, stdout=subprocess.PIPE, **kwargs)
        except (OSError, TypeError, ValueError):  # no interpreter to start (sys.executable None, ...)
            self._proc = None

    def submit(self, job: str, **kwargs) -> None:
        """Hand a recording over (job: one of JOBS, kwargs: its arguments). Returns once the data
        is pickled; a thread writes it to the writer."""
        if job not in JOBS:
            raise ValueError(f"unknown recording job {job!r} (expected one of {', '.join(JOBS)})")
        if self._job is not None:
            raise RuntimeError("RecordingWriter: wait() for the previous recording first")
        if "path" in kwargs:  # the writer may not share our working folder for long
            kwargs["path"] = Path(os.path.abspath(kwargs["path"]))
        self._next_id += 1
        state = {"id": self._next_id, "name": job, "kwargs": kwargs, "sender": None, "error": None}
        self._job = state
        if self._proc is None or self._proc.poll() is not None:
            return
        try:
            payload = pickle.dumps((state["id"], job, kwargs), protocol=pickle.HIGHEST_PROTOCOL)
        except Exception:  # noqa: BLE001 - unpicklable data: log it here, the writer stays usable
            return
        state["sent"] = True
        state["bytes"] = len(payload)

        def send() -> None:
            try:
                _write_frame(self._proc.stdin, payload)
            except (OSError, ValueError) as exc:  # the writer is gone (broken pipe)
                state["error"] = exc

        sender = threading.Thread(target=send, name="skyscout-recording-sender", daemon=True)
        state["sender"] = sender
        sender.start()

    def wait(self) -> Path:
        """The submitted recording's path once written; RecordingError with the reason if not."""
        state, self._job = self._job, None
        if state is None:
            raise RuntimeError("RecordingWriter: nothing submitted")
        if state.get("sent"):
            reply = self._reply(state)
            if reply is not None:
                status, payload = reply
                self.in_process = False
                if status == "ok":
                    return Path(payload)
                raise RecordingError(payload)
        self.in_process = True
        return run_in_process(state["name"], state["kwargs"])

    def _reply(self, state: dict):
        """(status, payload) from the writer, or None after stopping it (dead, stuck, garbled).

        The writer has timeout_s to warm up and take the data; once it has all of it, it must
        answer within reply_timeout_s (+ REPLY_S_PER_BYTE per byte handed over)."""
        box: dict = {}
        ready = threading.Event()
        if self._ready:
            ready.set()

        def receive() -> None:
            try:
                while True:
                    frame = pickle.loads(_read_frame(self._proc.stdout))
                    if frame == (0, "ready", None) and not ready.is_set():
                        ready.set()
                        continue
                    box["reply"] = frame
                    return
            except Exception as exc:  # noqa: BLE001 - EOF, a foreign frame, a bad pickle
                box["error"] = exc
                ready.set()  # no ready frame can come now: the wait below ends at once, not at timeout_s

        sender = state["sender"]
        receiver = threading.Thread(target=receive, name="skyscout-recording-receiver", daemon=True)
        receiver.start()
        t0 = time.monotonic()
        sender.join(self.timeout_s)
        ready.wait(max(0.0, self.timeout_s - (time.monotonic() - t0)))
        self._ready = ready.is_set() and "error" not in box
        if not sender.is_alive() and self._ready:
            receiver.join(self.reply_timeout_s + REPLY_S_PER_BYTE * state.get("bytes", 0))
        reply = box.get("reply")
        if (receiver.is_alive() or sender.is_alive() or state["error"] is not None
                or not (isinstance(reply, tuple) and len(reply) == 3 and reply[0] == state["id"])):
            self._stop(state)  # stuck, dead or garbled: none of its replies can be trusted now
            return None
        return reply[1], reply[2]

    def _stop(self, state: dict | None) -> None:
        """Kill the writer, wait for it, and remove the temporary file of its pending job."""
        proc, self._proc = self._proc, None
        if proc is None:
            return
        proc.kill()
        proc.wait()
        for f in (proc.stdin, proc.stdout):
            try:
                f.close()
            except OSError:
                pass
        path = state and state["kwargs"].get("path")
        if path is not None:

            temporary_path(Path(path), proc.pid).unlink(missing_ok=True)

    def close(self) -> None:
        """Stop the writer: end of its input makes it exit once idle (every recording it wrote is
        closed). Not waited for: its exit (~10 ms of unmapping) is no work of the command's; the
        process is reaped when the next writer starts."""
        if self._job is not None:  # leaving with a job pending (an exception): no recording
            state, self._job = self._job, None
            self._stop(state)
            return
        proc, self._proc = self._proc, None
        if proc is None:
            return
        for f in (proc.stdin, proc.stdout):
            try:
                f.close()
            except OSError:
                pass
        _EXITING.append(proc)

    def __enter__(self) -> "RecordingWriter":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def writer_for(rrd):
    """A RecordingWriter when a command has an --rrd (rrd not None), else a do-nothing context."""

    return RecordingWriter() if rrd is not None else nullcontext()


def report_failed_recording(rrd, error: RecordingError) -> int:
    """Say on stderr, in one line, that the recording rrd could not be written; the exit code (1)."""
    sys.stdout.flush()
    sys.stderr.write(f"--rrd: could not write the recording: {error} (got {str(rrd)!r})\n")
    return 1


_EXITING: list[subprocess.Popen] = []  # closed writers not yet reaped


def _reap() -> None:
    _EXITING[:] = [p for p in _EXITING if p.poll() is None]


def run_in_process(job: str, kwargs: dict) -> Path:
    """Run a recording job in this process; RecordingError (one line) if it cannot be written."""
    try:
        return Path(_run(job, kwargs))
    except Exception as exc:  # noqa: BLE001 - reported as one line, like the writer's reply
        raise RecordingError(error_reason(exc)) from exc


def _run(job: str, kwargs: dict):

    return getattr(viz, job)(**kwargs)


def error_reason(exc: Exception) -> str:
    """One line for an exception: the OS reason and file, or the type and message."""
    if isinstance(exc, OSError) and exc.strerror:
        return f"{exc.strerror}" + (f": {exc.filename}" if exc.filename else "")
    return f"{type(exc).__name__}: {exc}"


_PENDING: dict = {}  # the temporary file of the recording the writer is writing: {"tmp": Path}


def _remove_pending_temp() -> None:
    tmp = _PENDING.get("tmp")
    if tmp is not None:
        try:
            os.unlink(tmp)
        except OSError:
            pass


def _parent_gone(parent_pid: int) -> None:
    """The command that started us is gone: remove the recording being written, and exit."""
    _remove_pending_temp()
    os._exit(1)


def _die_with_parent(parent_pid: int | None) -> None:
    """End this process when parent_pid (the command) ends: PR_SET_PDEATHSIG with SIGTERM on
    Linux, and a thread that polls getppid() every PARENT_POLL_S everywhere. Both remove the
    pending recording's temporary file first."""
    if parent_pid is None:
        return
    signal.signal(signal.SIGTERM, lambda signum, frame: _parent_gone(parent_pid))
    if sys.platform.startswith("linux"):
        try:
            ctypes.CDLL(None, use_errno=True).prctl(1, int(signal.SIGTERM), 0, 0, 0)  # 1: PR_SET_PDEATHSIG
        except (OSError, AttributeError):
            pass
    if os.getppid() != parent_pid:  # the command died before we could ask
        _parent_gone(parent_pid)

    def watch() -> None:
        while True:
            time.sleep(PARENT_POLL_S)
            if os.getppid() != parent_pid:
                _parent_gone(parent_pid)

    threading.Thread(target=watch, name="skyscout-writer-parent-watch", daemon=True).start()


def _serve(inp, out) -> None:
    """The writer's loop: warm up, say ready, then run requests until None, end of input or a
    bad frame."""
    try:
        # what unpickling a request needs (zones, plans, the trajectory: numpy only; the scene
        # stands in for the scenario, whose pydantic models would cost ~0.15 s more), then Rerun
        # and the blueprints (~0.4 s): all before the command hands anything over

        viz.warm_up()
    except Exception:  # noqa: BLE001 - every job will report the same problem
        pass
    try:
        _write_frame(out, pickle.dumps((0, "ready", None), protocol=pickle.HIGHEST_PROTOCOL))
    except OSError:
        return
    while True:
        try:
            request = pickle.loads(_read_frame(inp))
        except Exception:  # noqa: BLE001 - end of input, or the command died mid-frame: stop
            return
        if request is None:
            return
        job_id, job, kwargs = request
        try:
            if job not in JOBS:
                raise ValueError(f"unknown recording job {job!r}")
            if kwargs.get("path") is not None:
                _PENDING["tmp"] = temporary_path(Path(kwargs["path"]), os.getpid())
            reply = (job_id, "ok", str(_run(job, kwargs)))
        except Exception as exc:  # noqa: BLE001 - sent back as the reason
            reply = (job_id, "error", error_reason(exc))
        finally:
            _PENDING.pop("tmp", None)
        try:
            _write_frame(out, pickle.dumps(reply, protocol=pickle.HIGHEST_PROTOCOL))
        except OSError:  # the command is gone: nobody to tell
            return


def main() -> None:
    """The writer process: argv[1] is the command's pid (it dies with it)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the command's to handle; it stops us
    _die_with_parent(int(sys.argv[1]) if len(sys.argv) > 1 and sys.argv[1].isdigit() else None)
    try:
        os.nice(10)  # when the cores are contended, the command (plan, flight, outputs) goes first
    except (AttributeError, OSError):
        pass
    out = os.fdopen(os.dup(sys.stdout.fileno()), "wb")
    os.dup2(sys.stderr.fileno(), sys.stdout.fileno())  # stray prints go to stderr, not into the replies
    _serve(sys.stdin.buffer, out)
    try:
        out.close()
    except OSError:
        pass
    try:
        sys.stderr.flush()
    except OSError:
        pass
    os._exit(0)  # every recording is closed: skip the interpreter's and Rerun's teardown


if __name__ == "__main__":
    main()
