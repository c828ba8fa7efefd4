"""The run store of a campaign folder: one JSON (+ track, + log) per run, the manifest, the lock.

DIR/runs/run_00012.json is written last and atomically, so a run counts as done exactly when its
JSON exists and is this campaign's (the track run_00012.parquet and the log run_00012.log go
first); DIR/manifest.json holds the master seed, every run's seed, the config hash, versions, git
revision and platform. DIR/.lock is held (flock) by the one process running the campaign.
A run file is this campaign's when it is a JSON object with the run's index and seed and, in
files written since the hash was stored, the campaign's runs_hash; any other file (truncated,
foreign, edited) does not count and the run is flown again.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import platform
import subprocess
import threading
from datetime import datetime, timezone
from importlib import metadata
from pathlib import Path

import numpy as np

from skyscout.sim.config.campaign_spec import Campaign, CampaignSpec
from skyscout.sim.config.yamlio import InputError, Problem
from skyscout.sim.core.files import (
    InputFileError,
    _jsonable,
    read_input_text,
    sync_paths,
    write_bytes_atomic,
    write_json_atomic,
)

try:
    import fcntl
except ImportError:  # pragma: no cover - not POSIX: no lock
    fcntl = None

MANIFEST_FORMAT = "skyscout-campaign/1"
LOCK_NAME = ".lock"
RUN_FILE_MAX_BYTES = 16 << 20  # a run's JSON is ~2-20 kB (its error text at most ~20 kB)
MANIFEST_MAX_BYTES = 256 << 20  # 1e6 run seeds are ~21 MB


def run_path(out_dir: Path, index: int) -> Path:
    return out_dir / "runs" / f"run_{index:05d}.json"


def track_path(out_dir: Path, index: int) -> Path:
    return out_dir / "runs" / f"run_{index:05d}.parquet"


def old_track_path(out_dir: Path, index: int) -> Path:
    """Where campaign folders before the Parquet tracks kept them (still read)."""
    return out_dir / "runs" / f"run_{index:05d}.npz"


def log_path(out_dir: Path, index: int) -> Path:
    return out_dir / "runs" / f"run_{index:05d}.log"


def write_run(out_dir: Path, rec: dict, track: dict | None, log: str = "") -> None:
    """The log and track first, then the JSON: a run counts as done only once its JSON exists."""
    if log.strip():
        write_bytes_atomic(log_path(out_dir, rec["index"]), log.encode("utf-8"))
    if track:
        write_bytes_atomic(track_path(out_dir, rec["index"]), track_parquet(track))
    write_json_atomic(run_path(out_dir, rec["index"]), rec)


class RunWriter:
    """write_run for a campaign's finished runs, in a thread beside the dispatch loop, durable in
    groups: whatever runs came in while the last group was written form the next group; its logs
    and tracks are written, then fsynced (files and folder), then its JSONs, then those fsynced.
    So a JSON still exists only after its track is durable, as with write_run, at 2 fsync passes a
    group instead of 2 fsyncs a run on the dispatch loop (~22 ms a run, while a worker waited for
    its next task). A run the writer has not written yet (the campaign killed) has no JSON: it is
    flown again on --resume. The first write that fails stops the writer; its OSError is raised
    by the next put or by close (the runs after it are not written).

    with RunWriter(out_dir) as w: w.put(rec, track, log); leaving the block writes what is queued."""

    def __init__(self, out_dir: Path):
        self.out_dir = Path(out_dir)
        self._queue: list[tuple[dict, dict | None, str]] = []
        self._cv = threading.Condition()
        self._closing = False
        self._busy = False
        self._error: BaseException | None = None
        self._thread = threading.Thread(target=self._loop, name="skyscout-run-writer", daemon=True)
        self._thread.start()

    def __enter__(self) -> "RunWriter":
        return self

    def __exit__(self, *exc) -> None:
        self.close(raise_error=exc[0] is None)

    def put(self, rec: dict, track: dict | None, log: str = "") -> None:
        self._raise()
        with self._cv:
            self._queue.append((rec, track, log))
            self._cv.notify()

    def flush(self) -> None:
        """Wait until every run put so far is written (or the writer failed); raise its error."""
        with self._cv:
            self._cv.wait_for(lambda: self._error is not None or not (self._queue or self._busy))
        self._raise()

    def close(self, raise_error: bool = True) -> None:
        with self._cv:
            self._closing = True
            self._cv.notify()
        self._thread.join()
        if raise_error:
            self._raise()

    def _raise(self) -> None:
        if self._error is not None:
            raise self._error

    def _loop(self) -> None:
        while True:
            with self._cv:
                self._cv.wait_for(lambda: self._queue or self._closing)
                if not self._queue:
                    return
                group, self._queue, self._busy = self._queue, [], True
            try:
                if self._error is None:
                    self._write(group)
            except BaseException as exc:  # noqa: BLE001 - handed to the dispatch loop's thread
                self._error = exc
            finally:
                with self._cv:
                    self._busy = False
                    self._cv.notify_all()

    def _write(self, group: list[tuple[dict, dict | None, str]]) -> None:
        first: list[Path] = []
        for rec, track, log in group:
            i = rec["index"]
            if log.strip():
                first.append(write_bytes_atomic(log_path(self.out_dir, i), log.encode("utf-8"), durable=False))
            if track:
                first.append(write_bytes_atomic(track_path(self.out_dir, i), track_parquet(track), durable=False))
        sync_paths(first)
        written: list[Path] = []
        try:
            for rec, _, _ in group:
                written.append(write_json_atomic(run_path(self.out_dir, rec["index"]), rec, durable=False))
        except OSError:
            with contextlib.suppress(OSError):  # the run files before the one that failed stay durable
                sync_paths(written)
            raise
        sync_paths(written)


def track_parquet(track: dict[str, np.ndarray]) -> bytes:
    """A run's track (equal-length float columns) as a Parquet file's bytes."""
    import pyarrow as pa  # heavy (pyarrow 0.14 s): imported only where it is used
    import pyarrow.parquet as pq  # heavy (pyarrow 0.14 s): imported only where it is used

    sink = pa.BufferOutputStream()
    # no dictionary pages (floats seldom repeat: they only grow the file) and no column statistics (a file
    # is read whole): half the time and 17 % less space of the defaults, Snappy-compressed as they are
    pq.write_table(pa.table({k: pa.array(np.asarray(v, dtype=float)) for k, v in track.items()}), sink,
                   use_dictionary=False, write_statistics=False)
    return sink.getvalue().to_pybytes()


def read_run(out_dir: Path, index: int) -> dict | None:
    """The JSON of run index as written, or None when it is missing or not a JSON object (no
    check that it is this campaign's: read_checked_run does that)."""
    try:
        rec = json.loads(read_input_text(run_path(out_dir, index), RUN_FILE_MAX_BYTES))
    except (InputFileError, json.JSONDecodeError, RecursionError, ValueError):
        return None
    return rec if isinstance(rec, dict) else None


def read_checked_run(out_dir: Path, index: int, seed: int, runs_hash: str | None) -> tuple[dict | None, str | None]:
    """(record, None) for this campaign's finished run index; (None, None) when there is no run
    file; (None, reason) for a file that is not this campaign's run (corrupt, truncated, another
    campaign's, another seed's)."""
    p = run_path(out_dir, index)
    if not os.path.lexists(p):
        return None, None
    try:
        rec = json.loads(read_input_text(p, RUN_FILE_MAX_BYTES))
    except InputFileError as exc:
        return None, str(exc)
    except (json.JSONDecodeError, RecursionError, ValueError) as exc:
        return None, f"not valid JSON ({getattr(exc, 'msg', exc)})"
    if not isinstance(rec, dict):
        return None, "not a run record (a JSON object)"
    if rec.get("index") != index:
        return None, f"the record of another run (index {rec.get('index')!r})"
    if rec.get("seed") != seed:
        return None, f"flown with another seed ({rec.get('seed')!r}, this campaign's is {seed})"
    if runs_hash is not None and "runs_hash" in rec and rec["runs_hash"] != runs_hash:
        return None, "another campaign's run (runs_hash differs)"
    kinds = {"status": str, "passed": bool, "metrics": dict, "failed_checks": list}
    bad = [k for k, t in kinds.items() if not isinstance(rec.get(k), t)]
    if bad:
        return None, f"incomplete record ({', '.join(bad)} missing or of the wrong kind)"
    return rec, None


def read_track(out_dir: Path, index: int, columns: tuple[str, ...] | None = None) -> dict[str, np.ndarray] | None:
    """Run index's track {column: array}: the Parquet file, or the .npz of older campaign
    folders; None when there is none or it cannot be read. columns: only these (those the file
    has), else all. Read in this thread: pyarrow's thread pool cost ~4 ms a file, ~12 x the read.
    The arrays are numpy's own (a view would keep pyarrow's buffers, ~2 x the numbers)."""
    try:
        import pyarrow.parquet as pq  # heavy (pyarrow 0.14 s): imported only where it is used

        with pq.ParquetFile(track_path(out_dir, index), pre_buffer=False) as f:  # one small file: no read-ahead
            names = f.schema_arrow.names if columns is None else [c for c in columns if c in f.schema_arrow.names]
            table = f.read(columns=names, use_threads=False)
        return {name: np.array(table.column(name).to_numpy()) for name in table.column_names}
    except FileNotFoundError:
        pass
    except Exception:  # noqa: BLE001 - a corrupt or truncated file (ArrowInvalid, OSError): no track
        return None
    try:
        with np.load(old_track_path(out_dir, index), allow_pickle=False) as z:
            return {k: z[k] for k in z.files if columns is None or k in columns}
    except Exception:  # noqa: BLE001 - missing, corrupt (BadZipFile, ValueError, OSError): no track
        return None


def runs_hash(spec: CampaignSpec, base_raw: dict) -> str:
    """sha256 of what decides every run's flight (the campaign spec less n_runs, and the base
    scenario data): run i is the same run for any n_runs > i, so --runs can extend a campaign."""
    blob = json.dumps({"campaign": spec.model_dump(mode="json", exclude={"n_runs"}), "base": _jsonable(base_raw)},
                      sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(blob.encode()).hexdigest()


@contextlib.contextmanager
def campaign_lock(out_dir: Path):
    """Hold DIR/.lock (flock, exclusive) for the with-block: InputError at once when another
    process holds it. The kernel releases the lock when its process ends, however it ends, so a
    lock left by a killed campaign never blocks the next one. The file stays (holding the pid)."""
    out_dir.mkdir(parents=True, exist_ok=True)
    if fcntl is None:  # pragma: no cover
        yield
        return
    fd = os.open(out_dir / LOCK_NAME, os.O_RDWR | os.O_CREAT | getattr(os, "O_CLOEXEC", 0), 0o666)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.pread(fd, 32, 0).decode("ascii", "replace").strip()
            raise InputError([Problem(str(out_dir), None, "", "another campaign is running in this folder"
                                      + (f" (pid {holder})" if holder.isdigit() else "")
                                      + ": wait for it to end, or choose another --out")]) from None
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        yield
    finally:
        os.close(fd)


def _git_revision() -> dict:
    root = Path(__file__).resolve().parents[2]  # the checkout this package runs from, if any
    try:
        rev = subprocess.run(["git", "rev-parse", "HEAD"], cwd=root, capture_output=True, text=True, timeout=10)
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=root,
                               capture_output=True, text=True, timeout=10)
        if rev.returncode == 0:
            return {"revision": rev.stdout.strip(), "dirty": bool(dirty.stdout.strip())}
    except (OSError, subprocess.SubprocessError):
        pass
    return {"revision": None, "dirty": None}


def _versions() -> dict:

    out = {"python": platform.python_version()}
    for dist in ("skyscout", "numpy", "scipy", "jsbsim", "pydantic", "PyYAML", "rerun-sdk", "matplotlib",
                 "distributed", "pyarrow"):
        try:
            out[dist] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            out[dist] = None
    return out


def build_manifest(campaign: Campaign, seeds: list[int], executor_text: str) -> dict:
    return {
        "format": MANIFEST_FORMAT,
        "name": campaign.spec.name,
        "campaign_file": str(Path(campaign.source).resolve()),
        "base_file": str(campaign.base_path),
        "config_hash": campaign.config_hash(),
        "runs_hash": runs_hash(campaign.spec, campaign.base_raw),
        "master_seed": campaign.spec.master_seed,
        "n_runs": campaign.spec.n_runs,
        "run_seeds": seeds,
        "campaign": campaign.spec.model_dump(mode="json"),
        "base_scenario": _jsonable(campaign.base_raw),
        "versions": _versions(),
        "git": _git_revision(),
        "platform": {"system": platform.system(), "release": platform.release(), "machine": platform.machine(),
                     "python_implementation": platform.python_implementation(), "cpus": os.cpu_count()},
        "executor": executor_text,
        "created_utc": datetime.now(timezone.utc).isoformat(timespec="seconds"),
    }


def read_manifest(out_dir: Path) -> dict:
    """DIR/manifest.json, checked: InputError (one line) for a folder that is not a campaign
    folder, or a manifest that is not valid JSON or lacks what a campaign needs."""
    p = out_dir / "manifest.json"
    if not out_dir.is_dir():
        why = "is a file, not a campaign folder" if out_dir.exists() else "no such campaign folder"
        raise InputError([Problem(str(out_dir), None, "", why)])
    if not os.path.lexists(p):
        raise InputError([Problem(str(out_dir), None, "", "not a campaign folder (no manifest.json)")])
    try:
        m = json.loads(read_input_text(p, MANIFEST_MAX_BYTES))
    except InputFileError as exc:
        raise InputError([Problem(str(p), None, "", str(exc))]) from None
    except json.JSONDecodeError as exc:
        raise InputError([Problem(str(p), exc.lineno, "", f"not valid JSON: {exc.msg}")]) from None
    except (RecursionError, ValueError) as exc:
        raise InputError([Problem(str(p), None, "", f"not valid JSON: {exc}")]) from None
    if not isinstance(m, dict):
        raise InputError([Problem(str(p), 1, "", "not a campaign manifest (a JSON object)")])
    if m.get("format") != MANIFEST_FORMAT:
        raise InputError([Problem(str(p), None, "format", f"expected {MANIFEST_FORMAT}", m.get("format"), True)])
    kinds = {"n_runs": int, "master_seed": int, "run_seeds": list, "campaign": dict, "base_scenario": dict,
             "base_file": str, "config_hash": str}
    for key, kind in kinds.items():
        v = m.get(key)
        if not isinstance(v, kind) or isinstance(v, bool):
            raise InputError([Problem(str(p), None, key, f"missing or not {kind.__name__} (corrupt manifest?)",
                                      _kind_of(v), key in m)])
    if m["n_runs"] < 1 or len(m["run_seeds"]) != m["n_runs"] or not all(
            isinstance(x, int) and not isinstance(x, bool) for x in m["run_seeds"]):
        raise InputError([Problem(str(p), None, "run_seeds", f"expected n_runs ({m['n_runs']}) whole numbers "
                                  "(corrupt manifest?)")])
    return m


def _kind_of(v):
    """v itself when short to show, else what kind of value it is."""
    return f"a {type(v).__name__}" if isinstance(v, (list, dict)) else v
