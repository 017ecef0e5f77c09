"""A world's physics as compiled code sees it: MuJoCo's C functions and the world's arrays, for numba.

A closed-loop walk (robot_agent.closed_loop) reads the sensors, runs its engine and steps the physics
at every control step; done from Python, the calls around each ``mj_step`` cost about as much as the
physics. ``Physics`` hands compiled code what it needs to do the whole step itself: MuJoCo's own
``mj_step`` and ``mj_getState`` (the very library the mujoco package calls, so the stepping is bit for
bit the same), the addresses of the world's mjModel and mjData, and numpy views of the state it reads
and writes. The functions are numba "first-class functions" (the wrapper address protocol): compiled
code calls them through their address, and a kernel that takes them stays cacheable, its type being
the signature alone.

The library is looked up beside the mujoco package's extension modules, where its wheels ship it. A
mujoco installed another way may keep it elsewhere: then ``AVAILABLE`` is False, ``UNAVAILABLE`` says
why, and trials step closed-loop walks from Python instead (the same walk, only slower).
"""

from __future__ import annotations

import ctypes
import logging
from pathlib import Path
from typing import NamedTuple

import mujoco
import numba
import numba.experimental.function_type
import numpy as np
from numba import types

LIBRARY_NAMES = ("libmujoco.so*", "libmujoco.*.dylib", "libmujoco.dylib", "mujoco.dll")  # wheels'


def find_library(directory: Path) -> Path | None:
    """The MuJoCo shared library in ``directory`` (Linux, macOS or Windows wheels' name), or None."""
    for pattern in LIBRARY_NAMES:
        found = sorted(directory.glob(pattern))
        if found:
            return found[-1]
    return None


def _load(directory: Path) -> tuple[ctypes.CDLL | None, str | None]:
    """(the library, None), or (None, why it cannot be had)."""
    path = find_library(directory)
    if path is None:
        return None, f"no MuJoCo shared library ({', '.join(LIBRARY_NAMES)}) in {directory}"
    try:
        return ctypes.CDLL(str(path)), None
    except OSError as exc:
        return None, f"{path} does not load: {exc}"


_LIBRARY, UNAVAILABLE = _load(Path(mujoco.__file__).parent)
AVAILABLE = _LIBRARY is not None
if not AVAILABLE:
    logging.getLogger(__name__).warning("closed-loop walks are stepped from Python: %s", UNAVAILABLE)
STATE = int(mujoco.mjtState.mjSTATE_FULLPHYSICS)  # what World saves and restores: time, qpos, qvel, ...


class _Function(numba.types.WrapperAddressProtocol):
    """A C function of libmujoco by name, with its numba signature (pointers as intp)."""

    def __init__(self, name: str, signature) -> None:
        self._address = ctypes.cast(getattr(_LIBRARY, name), ctypes.c_void_p).value
        self._signature = signature

    def __wrapper_address__(self) -> int:
        return self._address

    def signature(self):
        return self._signature


if AVAILABLE:
    MJ_STEP = _Function("mj_step", types.void(types.intp, types.intp))  # (model, data)
    MJ_GETSTATE = _Function("mj_getState", types.void(types.intp, types.intp, types.uintp, types.int32))
else:
    MJ_STEP = MJ_GETSTATE = None


class Physics(NamedTuple):
    """One world's physics for compiled code: the functions, the model and data addresses, views of
    the controls, positions, velocities, sensor readings and warning counters (numpy arrays that are
    the world's own memory), and where the robot's parts are in them (index arrays)."""

    step: _Function
    get_state: _Function
    model: int
    data: int
    ctrl: np.ndarray
    qpos: np.ndarray
    qvel: np.ndarray
    sensordata: np.ndarray
    warnings: np.ndarray  # number of each mjtWarning since the reset
    leg_act: np.ndarray  # the legs' actuators, in leg order
    imu: np.ndarray  # the accelerometer's, then the gyro's sensordata positions
    touch: np.ndarray  # each foot's touch sensor position
    root_qpos: int  # the torso's free joint: x, y, z, then its quaternion
    state_size: int  # of a STATE state


BAD_QACC = int(mujoco.mjtWarning.mjWARN_BADQACC)  # the warning World.instability_warnings counts
