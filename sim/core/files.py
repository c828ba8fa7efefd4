"""Output files written atomically (temp file + rename), so a killed run never leaves half a file;
input files read with a bound (regular files only, a size cap), so a pipe, a device or a huge
file is one clear problem instead of a hang or gigabytes of memory."""

from __future__ import annotations

import contextlib
import json
import math
import os
import random
import re
import stat
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

INPUT_MAX_BYTES = 1 << 20  # 1 MiB: the largest shipped scenario is ~2 kB, a 10,000-vertex map ~300 kB


class InputFileError(ValueError):
    """An input file that cannot be read as one: the reason, as a short phrase."""


def read_input_bytes(path: str | Path, max_bytes: int = INPUT_MAX_BYTES) -> bytes:
    """The bytes of a regular file of at most max_bytes [bytes]; InputFileError otherwise.

    The file is opened without blocking (a FIFO with no writer would wait forever) and checked
    on the open descriptor, so what is read is what was checked; at most max_bytes + 1 bytes are
    read, so a file that grows while it is read (or /dev/zero behind a symbolic link) is bounded."""
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_CLOEXEC", 0))
    except OSError as exc:
        raise InputFileError(f"cannot read file: {exc.strerror or exc}") from None
    try:
        st = os.fstat(fd)
        if stat.S_ISDIR(st.st_mode):
            raise InputFileError("is a folder, not a file")
        if not stat.S_ISREG(st.st_mode):
            raise InputFileError("is not a regular file (a pipe, a device or a socket)")
        if st.st_size > max_bytes:
            raise InputFileError(f"is larger than the {_size(max_bytes)} an input file may be ({_size(st.st_size)})")
        chunks, n = [], 0
        while n <= max_bytes:
            chunk = os.read(fd, min(1 << 16, max_bytes + 1 - n))
            if not chunk:
                break
            chunks.append(chunk)
            n += len(chunk)
        if n > max_bytes:
            raise InputFileError(f"is larger than the {_size(max_bytes)} an input file may be")
        return b"".join(chunks)
    except OSError as exc:
        raise InputFileError(f"cannot read file: {exc.strerror or exc}") from None
    finally:
        os.close(fd)


def read_input_text(path: str | Path, max_bytes: int = INPUT_MAX_BYTES) -> str:
    """read_input_bytes decoded as UTF-8 (InputFileError for binary or other encodings)."""
    data = read_input_bytes(path, max_bytes)
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise InputFileError(f"is not UTF-8 text (byte {exc.start + 1} is {data[exc.start]:#04x})") from None


def _size(n: int) -> str:
    return f"{n / (1 << 20):.3g} MiB" if n >= 1 << 20 else f"{n / 1024:.3g} KiB" if n >= 1024 else f"{n} bytes"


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


# ----- atomic outputs ------------------------------------------------------------------------------
# A file is written to a temporary file beside it and renamed over it once complete, so a reader
# (or a killed writer) sees the old file or the new one, never half of one. The temporary file is
# named `.NAME.tmp-PID-RANDOM`: a killed process leaves one behind, and the next process that
# writes into that folder removes every such file whose PID is no longer a live process.
_TEMP_RE = re.compile(r"^\.(?P<name>.+)\.tmp-(?P<pid>[0-9]+)-[0-9a-z]{8}$")
_RANDOM = random.SystemRandom()
_swept: set[str] = set()  # folders this process has cleaned of stale temporary files


def temp_path_for(path: str | Path) -> Path:
    """A fresh temporary name for path in its folder: `.NAME.tmp-PID-RANDOM` (RANDOM: 8 of [0-9a-z])."""
    path = Path(path)
    rand = "".join(_RANDOM.choice("0123456789abcdefghijklmnopqrstuvwxyz") for _ in range(8))
    return path.with_name(f".{path.name}.tmp-{os.getpid()}-{rand}")


def _pid_alive(pid: int) -> bool:
    if pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except PermissionError:  # another user's live process
        return True
    except (ProcessLookupError, OverflowError):
        return False
    return True


def clean_stale_temps(folder: str | Path) -> list[Path]:
    """Remove the temporary files of atomic writes in folder whose writing process is gone (a
    kill -9, a power cut); the removed paths. A live process's temporary file is left alone."""
    removed = []
    try:
        entries = list(os.scandir(folder))
    except OSError:
        return removed
    for e in entries:
        m = _TEMP_RE.match(e.name)
        if m is None or int(m["pid"]) == os.getpid() or _pid_alive(int(m["pid"])):
            continue
        try:
            if e.is_file(follow_symlinks=False):
                os.unlink(e.path)
                removed.append(Path(e.path))
        except OSError:
            pass
    return removed


def _sweep_once(folder: Path) -> None:
    """clean_stale_temps(folder) the first time this process writes there (a folder of 10,000 run
    files is listed once, not at each write)."""
    key = os.path.abspath(folder)
    if key not in _swept:
        _swept.add(key)
        clean_stale_temps(folder)


def _plain_open_mode(path: Path) -> int:
    """The permission bits open(path, "w") would leave: an existing file's own, else 0o666 less
    the umask."""
    try:
        st = os.stat(path)
        if stat.S_ISREG(st.st_mode):
            return stat.S_IMODE(st.st_mode)
    except OSError:
        pass
    umask = os.umask(0)
    os.umask(umask)
    return 0o666 & ~umask


@contextlib.contextmanager
def open_atomic(path: str | Path, durable: bool = True):
    """A binary file to write path's new content into: renamed over path when the with-block ends
    normally, removed (path untouched) when it raises. Its mode is what a plain open() would give
    (an existing file keeps its own; a new one 0o666 less the umask). durable: fsync the content
    before the rename; False leaves that to the caller (sync_paths after a group of writes)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    _sweep_once(path.parent)
    mode = _plain_open_mode(path)
    tmp = temp_path_for(path)
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_CLOEXEC", 0), 0o600)
    try:
        with os.fdopen(fd, "wb") as fh:
            os.fchmod(fh.fileno(), mode)
            yield fh
            fh.flush()
            if durable:
                os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException as exc:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        if isinstance(exc, OSError) and exc.filename is None and exc.errno is not None:
            raise OSError(exc.errno, exc.strerror, str(path)) from exc  # a full disk names the file it hit
        raise


def write_bytes_atomic(path: str | Path, data: bytes, durable: bool = True) -> Path:
    """Write data to path atomically (open_atomic); path."""
    with open_atomic(path, durable) as fh:
        fh.write(data)
    return Path(path)


def sync_paths(paths: list[Path]) -> None:
    """Make files written with durable=False durable: fsync each file, then each folder they are in
    (so their renames survive a power cut too). A name without a file is skipped. OSError names the
    file it hit."""
    for p in [*paths, *dict.fromkeys(Path(p).parent for p in paths)]:
        try:
            fd = os.open(p, os.O_RDONLY | getattr(os, "O_CLOEXEC", 0))
        except FileNotFoundError:
            continue
        try:
            os.fsync(fd)
        except OSError as exc:
            if exc.filename is None and exc.errno is not None:
                raise OSError(exc.errno, exc.strerror, str(p)) from exc
            raise
        finally:
            os.close(fd)


def save_figure_atomic(fig, path: str | Path, **savefig_kwargs) -> Path:
    """fig.savefig to path atomically, in the format its suffix names (PNG when it names none
    matplotlib writes, and for a path without a suffix, which is written as named)."""
    suffix = Path(path).suffix[1:].lower()
    fmt = suffix if suffix in fig.canvas.get_supported_filetypes() else "png"
    with open_atomic(path) as fh:
        fig.savefig(fh, format=fmt, **savefig_kwargs)
    return Path(path)


def write_text_atomic(path: str | Path, text: str, durable: bool = True) -> Path:
    return write_bytes_atomic(path, text.encode("utf-8"), durable)


def write_json_atomic(path: str | Path, obj: Any, durable: bool = True) -> Path:
    return write_text_atomic(path, json.dumps(_jsonable(obj), indent=2, sort_keys=False) + "\n", durable)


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
    for name in rest + ([] if is_dir else [temp_path_for(path).name]):
        if len(os.fsencode(name)) > name_max:
            return f"a name is longer than the file system allows ({name_max} bytes)"
    try:
        with tempfile.TemporaryFile(dir=folder):
            pass
    except OSError as exc:
        return f"cannot write in {folder} ({exc.strerror or exc})"
    return None


def _same_file_key(path: Path) -> str:
    """One spelling per file: absolute, symbolic links of existing parts resolved, case as the
    file system compares it."""
    return os.path.normcase(os.path.realpath(os.path.abspath(path)))


def output_alias_problems(named: list[tuple[str, Path, tuple[str, ...] | None]]) -> list[tuple[str, Path, str]]:
    """Outputs that would write the same file: (option, path, reason) for each output naming a
    file an earlier one writes. named: (option, path, files) with files None for a file output,
    or the names a folder output writes inside it (the folder itself counts too)."""
    written: dict[str, str] = {}  # file key -> what writes it
    out = []
    for option, path, files in named:
        own = [(_same_file_key(path), f"{option}" if files is None else f"the {option} folder")]
        own += [(_same_file_key(path / name), f"{option}'s {name}") for name in (files or ())]
        clash = next((written[k] for k, _ in own if k in written), None)
        if clash is not None:
            out.append((option, path, f"names the same file as {clash}: one would replace the other"))
            continue
        written.update((k, label) for k, label in own)
    return out
