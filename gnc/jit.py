"""One statement per law, compiled when numba imports: the laws of gnc/ are written once in the
subset numba compiles; this module compiles them (njit, cache=True) into a namespace of their own
and leaves the module's functions themselves uncompiled, as the fallback and the test oracle.

Units and frames are those of the laws' own modules. Why two namespaces and not `.py_func`: a
compiled law calls compiled laws, so `law.py_func` would still run its callees compiled; the
uncompiled laws here call each other uncompiled, all the way down.
"""

from __future__ import annotations

import hashlib
from pathlib import Path
from types import FunctionType, SimpleNamespace

try:
    from numba import config as _numba_config
    from numba import njit
except ImportError:  # without numba every law runs uncompiled: the same numbers, slower
    njit = None
else:
    if _numba_config.DISABLE_JIT:  # NUMBA_DISABLE_JIT=1: nothing compiled, as without numba
        njit = None

AVAILABLE = njit is not None


def sources_digest(paths) -> str:
    """A digest of the contents of the files `paths` (any order, repeats ignored)."""
    h = hashlib.sha256()
    for path in sorted({str(Path(p).resolve()) for p in paths}):
        h.update(Path(path).read_bytes())
    return h.hexdigest()


def depends_on(kernel, digest: str) -> None:
    """Make a cached kernel's machine code stale when any file of a sources_digest changes, not
    only its own (take the digest once for the kernels that share the files).

    numba's on-disk cache is checked against the stamp (mtime, size) of the file that defines the
    kernel alone, while a kernel that calls compiled code of other files carries that code in its
    cached machine code: edit a law in autopilot.py and the FCC step cached beside fcc.py would
    still fly the old one. This adds `digest` to the stamp the cache is checked
    against (and saved with). Call it before the kernel's first call. Without numba's cache (no
    numba, NUMBA_DISABLE_JIT, a numba whose cache lacks these attributes) it does nothing."""
    cache_file = getattr(getattr(kernel, "_cache", None), "_cache_file", None)
    stamp = getattr(cache_file, "_source_stamp", None)
    if stamp is not None:
        cache_file._source_stamp = (stamp, digest)


def compile_laws(module_globals: dict, names: tuple[str, ...], *imported: SimpleNamespace,
                 subset: dict | None = None) -> SimpleNamespace | None:
    """The functions `names` of a module compiled, as a namespace (None without numba).

    Each is the module function's own code over a copy of the module's globals in which these
    names, and the names the module imported from `imported` (other modules' compiled laws), are
    the compiled forms; so a compiled law calls only compiled laws. subset: globals replaced by
    their spelling in the numba subset (a function numba lacks, by one it has that gives the same
    bits). Compilation is lazy (first call) and cached beside the source file, stale when that file
    or a file of `imported`'s laws changes (depends_on); the namespace's `law_sources` lists them."""
    if njit is None:
        return None
    sources = {module_globals["__file__"]}
    for laws in imported:
        sources.update(laws.law_sources)
    digest = sources_digest(sources) if imported else None
    scope = dict(module_globals)
    scope.update(subset or {})
    for laws in imported:
        for name, fn in vars(laws).items():
            if name in scope:
                scope[name] = fn
    out = {}
    for name in names:
        fn = module_globals[name]
        copy = FunctionType(fn.__code__, scope, fn.__name__, fn.__defaults__, fn.__closure__)
        copy.__qualname__ = fn.__qualname__
        scope[name] = out[name] = njit(cache=True, nogil=True)(copy)
        if digest is not None:
            depends_on(out[name], digest)
    return SimpleNamespace(**out, law_sources=tuple(sorted(sources)))
