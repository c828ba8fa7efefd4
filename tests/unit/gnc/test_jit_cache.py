"""gnc.jit's on-disk kernel cache goes stale with the laws a kernel calls, not only with its own file:
a law edited in one module is what every compiled caller in another module flies next time."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap

import pytest

from skyscout.gnc import fcc, jit

needs_numba = pytest.mark.skipif(not jit.AVAILABLE, reason="numba is not installed (or NUMBA_DISABLE_JIT is set)")

CALLEE = """
from skyscout.gnc.jit import compile_laws
def f(x):
    return x + {k}
LAWS = compile_laws(globals(), ("f",))
"""
CALLER = """
import callee
from callee import f
from skyscout.gnc.jit import compile_laws
def g(x):
    return f(x) * 2.0
LAWS = compile_laws(globals(), ("g",), callee.LAWS)
"""


def _fly(folder) -> str:
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}  # the cache beside the files
    res = subprocess.run([sys.executable, "-c", "import caller, callee; print(caller.LAWS.g(1.0), callee.LAWS.f(1.0))"],
                         cwd=folder, env=env, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    return res.stdout.strip()


@needs_numba
def test_a_cached_caller_flies_the_edited_callee(tmp_path):
    """GIVEN a compiled caller cached beside its file WHEN only the callee's file changes (the same
    size, the caller's file untouched) THEN the next process's caller calls the new callee, and the
    one after loads that from the cache with the same result."""
    (tmp_path / "callee.py").write_text(textwrap.dedent(CALLEE.format(k="1.0")))
    (tmp_path / "caller.py").write_text(textwrap.dedent(CALLER))
    assert _fly(tmp_path) == "4.0 2.0"
    (tmp_path / "callee.py").write_text(textwrap.dedent(CALLEE.format(k="2.0")))
    assert _fly(tmp_path) == "6.0 3.0"  # numba alone would load the cached 4.0 (it checks caller.py only)
    assert _fly(tmp_path) == "6.0 3.0"
    assert any(p.suffix == ".nbc" and p.name.startswith("caller.g") for p in (tmp_path / "__pycache__").iterdir())


@needs_numba
def test_the_fcc_step_depends_on_the_guidance_and_autopilot_files(tmp_path):
    """The FCC's compiled step lists the files of the laws it calls; the digest is of the contents,
    whatever the order or repeats, and changes with one byte of one file."""
    assert {os.path.basename(p) for p in fcc.LAWS.law_sources} >= {"fcc.py", "guidance.py", "autopilot.py"}
    a, b = tmp_path / "a.py", tmp_path / "b.py"
    a.write_text("x = 1\n")
    b.write_text("y = 2\n")
    d = jit.sources_digest([a, b])
    assert jit.sources_digest([b, a, b]) == d
    b.write_text("y = 3\n")
    assert jit.sources_digest([a, b]) != d
