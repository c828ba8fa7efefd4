"""Python child processes that import skyscout exactly as this process does.

`python -m pkg.mod` and `python -c` put the child's current folder first on its path, so a
`skyscout/` (or `sim/`) folder where a child starts would run instead of the package (a Dask
worker's folder is anyone's). A child started with python_child_argv gets -P (no current folder)
and this process's own path, made absolute and without the current folder, before its code runs.
"""

from __future__ import annotations

import json
import os
import sys


def child_sys_path() -> list[str]:
    """This process's sys.path for a child: entries made absolute, the current folder ('' or its
    absolute spelling) dropped, order kept."""
    cwd = os.path.abspath(os.getcwd())
    out = []
    for p in sys.path:
        if not isinstance(p, str) or p in ("", "."):
            continue
        a = os.path.abspath(p)
        if a != cwd and a not in out:
            out.append(a)
    return out


def python_child_argv(code: str, *args: str) -> list[str]:
    """argv that runs code in a fresh interpreter (this one's executable) with child_sys_path():
    the path travels as the first argument and is removed before code runs (which sees sys.argv
    as ['-c', *args]). Faulthandler is on, so a crash leaves its Python stack on stderr."""
    prelude = "import sys, json; sys.path[:] = json.loads(sys.argv.pop(1)); "
    return [sys.executable, "-P", "-X", "faulthandler", "-c", prelude + code, json.dumps(child_sys_path()), *args]
