"""Fixtures shared by the harness's tests."""

from __future__ import annotations

import errno
import os
from pathlib import Path

import pytest


@pytest.fixture
def disk_full_at(monkeypatch):
    """disk_full_at(name): from then on, the atomic writes of sim.core.files fail with ENOSPC when
    they would move a file called name into place (os.replace), as on a disk that filled up there;
    every other write goes through. Returns a function that frees the disk again."""
    from skyscout.sim.core import files

    def arm(name: str):
        real = os.replace

        def full(src, dst, *a, **kw):
            if Path(dst).name == name:
                raise OSError(errno.ENOSPC, "No space left on device", str(dst))
            return real(src, dst, *a, **kw)

        monkeypatch.setattr(files.os, "replace", full)
        return lambda: monkeypatch.setattr(files.os, "replace", real)

    return arm
