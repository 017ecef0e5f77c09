"""Compiled kernels: ``njit`` is numba's, caching the machine code on disk, keyed by the kernels' sources.

The closed-loop engines (robot_agent.cpg, robot_agent.biped) and the leg IK (robot_agent.kinematics) run
their per-step arithmetic in numba kernels: one call per control step instead of dozens of numpy calls on
arrays of a few elements; vision, the pose filter and the head camera's frustum culling (sim_field.camera)
theirs per frame. Kernels are compiled on first use and cached, so a process after the first loads
them (tens of ms) instead of compiling them (seconds).

Numba keys a cached kernel by its own file only: a kernel that calls a kernel of another file, or reads a
constant of another module (constants are compiled in), would keep running stale code after that other
file changed. So every kernel lives in KERNEL_SOURCES, and the cache directory is named after a hash of
all of them: changing any of them compiles everything afresh, in a new directory. The directory is under
the user's cache (XDG_CACHE_HOME, else ~/.cache), gaitevo/numba-<hash>, or the temporary directory's if
that cannot be written; NUMBA_CACHE_DIR, if set, wins.
"""

from __future__ import annotations

import hashlib
import os
import tempfile
from pathlib import Path

import numba

ROOT = Path(__file__).resolve().parents[1]
KERNEL_SOURCES = (  # the files whose kernels (and constants compiled into them) the cache depends on
    "robot_agent/closed_loop.py",
    "robot_agent/kinematics.py",
    "robot_agent/latency.py",
    "robot_agent/localisation.py",
    "robot_agent/vision.py",
    "robot_agent/cpg/*.py",
    "robot_agent/biped/*.py",
    "sim_field/biped.py",
    "sim_field/camera.py",
    "sim_field/native.py",
)


def _cache_dir() -> str:
    digest = hashlib.sha256(numba.__version__.encode())
    for pattern in KERNEL_SOURCES:
        for path in sorted(ROOT.glob(pattern)):
            digest.update(path.read_bytes())
    name = f"numba-{digest.hexdigest()[:16]}"
    user = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "gaitevo" / name
    try:
        user.mkdir(parents=True, exist_ok=True)
        tempfile.TemporaryFile(dir=user).close()  # writable (numba checks so too, and fails if not)
    except OSError:
        return str(Path(tempfile.gettempdir()) / f"gaitevo-{name}")
    return str(user)


if not os.environ.get("NUMBA_CACHE_DIR"):
    numba.config.CACHE_DIR = _cache_dir()


def njit(function):
    """numba.njit(cache=True) of ``function``, cached as the module docstring says."""
    return numba.njit(cache=True)(function)


class Bound:
    """An njit kernel called without numba's dispatch after its first call.

    Dispatch types every argument on every call, in Python for tuples: about 0.2 ms a call for the
    closed-loop engines' nested tuples of arrays (robot_agent.cpg, robot_agent.biped), against about 13 us
    through the machine code's own entry. At its first call a Bound compiles the kernel (or loads it from
    the cache) for the arguments' types and keeps that entry; later calls go straight to it. So a Bound is
    only for calls whose arguments keep their types (the same dtypes, dimensions and layouts, tuples of
    the same shape): an engine makes its own at the start of each walk.
    """

    def __init__(self, kernel) -> None:
        self.kernel = kernel
        self._entry = None

    def __call__(self, *args):
        if self._entry is None:
            signature = tuple(self.kernel.typeof_pyval(value) for value in args)
            if signature not in self.kernel.overloads:
                self.kernel.compile(signature)
            self._entry = self.kernel.overloads[signature].entry_point
        return self._entry(*args)
