"""The run store of a campaign folder: one JSON (+ track, + log) per run, and the manifest.

DIR/runs/run_00012.json is written last and atomically, so a run counts as done exactly when its
JSON exists (the track run_00012.npz and the log run_00012.log go first); DIR/manifest.json holds
the master seed, every run's seed, the config hash, versions, git revision and platform.
"""

from __future__ import annotations

import io
import json
import os
import platform
import subprocess
from datetime import datetime, timezone
from importlib import metadata
from pathlib import Path

import numpy as np

from skyscout.sim.config.campaign_spec import Campaign
from skyscout.sim.config.yamlio import InputError, Problem
from skyscout.sim.core.files import _jsonable, write_bytes_atomic, write_json_atomic

MANIFEST_FORMAT = "skyscout-campaign/1"


def run_path(out_dir: Path, index: int) -> Path:
    return out_dir / "runs" / f"run_{index:05d}.json"


def track_path(out_dir: Path, index: int) -> Path:
    return out_dir / "runs" / f"run_{index:05d}.npz"


def log_path(out_dir: Path, index: int) -> Path:
    return out_dir / "runs" / f"run_{index:05d}.log"


def write_run(out_dir: Path, rec: dict, track: dict | None, log: str = "") -> None:
    """The log and track first, then the JSON: a run counts as done only once its JSON exists."""
    if log.strip():
        write_bytes_atomic(log_path(out_dir, rec["index"]), log.encode("utf-8"))
    if track:
        buf = io.BytesIO()
        np.savez(buf, **track)
        write_bytes_atomic(track_path(out_dir, rec["index"]), buf.getvalue())
    write_json_atomic(run_path(out_dir, rec["index"]), rec)


def read_run(out_dir: Path, index: int) -> dict | None:
    p = run_path(out_dir, index)
    try:
        return json.loads(p.read_text(encoding="utf-8"))
    except (FileNotFoundError, json.JSONDecodeError):
        return None


def read_track(out_dir: Path, index: int) -> dict[str, np.ndarray] | None:
    try:
        with np.load(track_path(out_dir, index)) as z:
            return {k: z[k] for k in z.files}
    except (FileNotFoundError, OSError, ValueError):
        return None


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
    p = out_dir / "manifest.json"
    try:
        m = json.loads(p.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise InputError([Problem(str(out_dir), None, "", "not a campaign folder (no manifest.json)")]) from None
    except json.JSONDecodeError as exc:
        raise InputError([Problem(str(p), exc.lineno, "", f"not valid JSON: {exc.msg}")]) from None
    if m.get("format") != MANIFEST_FORMAT:
        raise InputError([Problem(str(p), None, "format", f"expected {MANIFEST_FORMAT}", m.get("format"), True)])
    return m
