"""What produced a number: the versions of the code and its dependencies, and a fingerprint of
the source that computes it (a sweep's row identity, a run's ``versions``)."""

from __future__ import annotations

import functools
import hashlib
import platform
from pathlib import Path

import numpy as np


@functools.lru_cache(maxsize=1)
def source_fingerprint() -> str:
    """SHA-256 (first 16 hex digits) of this package's Python sources and the MJCF models it
    loads, by their paths relative to the package and their bytes.

    Why: the package version is not bumped by every change that moves a number, and a sweep that
    resumes on rows computed by other code would mix two models without a word. Any edit to those
    files changes it, a comment too: that costs a rerun, never a stale row."""
    from .vehicle import MODELS, mjcf_path

    here = Path(__file__).resolve().parent
    files = sorted(p for p in here.rglob("*.py") if "__pycache__" not in p.parts)
    digest = hashlib.sha256()
    for path in files:
        digest.update(path.relative_to(here).as_posix().encode() + b"\0" + path.read_bytes() + b"\0")
    for model in sorted(MODELS):
        path = mjcf_path(model)
        digest.update(f"mjcf/{path.name}".encode() + b"\0" + path.read_bytes() + b"\0")
    return digest.hexdigest()[:16]


def code_identity() -> str:
    """What decides a case's numbers besides its content: this source and MuJoCo's version."""
    import mujoco

    return f"source {source_fingerprint()}, mujoco {mujoco.__version__}"


def versions() -> dict[str, str]:
    """The versions that produce a result: this package's and its source's fingerprint, MuJoCo's,
    numpy's and Python's."""
    import mujoco

    from . import __version__

    return {"suspension": __version__, "source": source_fingerprint(), "mujoco": mujoco.__version__,
            "numpy": np.__version__, "python": platform.python_version()}
