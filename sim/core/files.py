"""Output files written atomically (temp file + rename), so a killed run never leaves half a file."""

from __future__ import annotations

import json
import math
import os
import tempfile
from pathlib import Path
from typing import Any
import numpy as np


def _jsonable(x: Any) -> Any:
    """numpy scalars/arrays -> Python; non-finite floats -> None (JSON has no NaN)."""
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return _jsonable(x.tolist())
    if isinstance(x, np.generic):
        return _jsonable(x.item())
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


def write_bytes_atomic(path: str | Path, data: bytes) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise
    return path


def write_text_atomic(path: str | Path, text: str) -> Path:
    return write_bytes_atomic(path, text.encode("utf-8"))


def write_json_atomic(path: str | Path, obj: Any) -> Path:
    return write_text_atomic(path, json.dumps(_jsonable(obj), indent=2, sort_keys=False) + "\n")


def output_path_problem(path: str | Path, is_dir: bool = False) -> str | None:
    """Why path cannot be written as a file (or created as a folder, is_dir), None when it can.

    Checked without side effects before a command starts its work: a folder where a file is
    wanted or the reverse, an existing device or pipe (a file output is replaced by rename), a
    broken symbolic link, a file among the parent folders, a name too long for the file system,
    or a nearest existing folder in which a file cannot be created (permissions, a read-only or
    virtual file system)."""
    try:
        return _output_path_problem(Path(path), is_dir)
    except OSError as exc:
        return f"cannot be used ({exc.strerror or exc})"


def _output_path_problem(path: Path, is_dir: bool) -> str | None:
    if os.path.lexists(path) and not path.exists():
        return "is a broken symbolic link"
    if path.exists():
        if is_dir and not path.is_dir():
            return "is a file, not a folder"
        if not is_dir and path.is_dir():
            return "is a folder, not a file"
        if not is_dir and not path.is_file():
            return "is not a regular file (a device or a pipe)"
    # walk the folders as written (not normalised: the OS does not skip `a_file/..` either)
    folder_parts = path.parts if is_dir else path.parts[:-1]
    folder = Path(folder_parts[0]) if folder_parts and path.is_absolute() else Path(".")
    rest = list(folder_parts[1:] if path.is_absolute() else folder_parts)
    while rest and (folder / rest[0]).exists():
        folder = folder / rest.pop(0)
        if not folder.is_dir():
            return f"{folder} is a file, not a folder"
    if rest and os.path.lexists(folder / rest[0]):
        return f"{folder / rest[0]} is a broken symbolic link"
    try:
        name_max = os.pathconf(folder, "PC_NAME_MAX")
    except (AttributeError, OSError, ValueError):
        name_max = 255
    for name in rest + ([] if is_dir else [path.name + ".123456789.tmp"]):
        if len(os.fsencode(name)) > name_max:
            return f"a name is longer than the file system allows ({name_max} bytes)"
    try:
        with tempfile.TemporaryFile(dir=folder):
            pass
    except OSError as exc:
        return f"cannot write in {folder} ({exc.strerror or exc})"
    return None
