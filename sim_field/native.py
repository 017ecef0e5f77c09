"""A world's physics as compiled code sees it: MuJoCo's C functions and the world's arrays, for numba.

A closed-loop walk (robot_agent.closed_loop) reads the sensors, runs its engine and steps the physics
at every control step; done from Python, the calls around each ``mj_step`` cost about as much as the
physics. ``Physics`` hands compiled code what it needs to do the whole step itself: MuJoCo's own
``mj_step`` and ``mj_getState`` (the very library the mujoco package calls, so the stepping is bit for
bit the same), the addresses of the world's mjModel and mjData, and numpy views of the state it reads
and writes. The functions are numba "first-class functions" (the wrapper address protocol): compiled
code calls them through their address, and a kernel that takes them stays cacheable, its type being
the signature alone.
"""

from __future__ import annotations

import ctypes
from pathlib import Path
from typing import NamedTuple

import mujoco
import numba
import numba.experimental.function_type
import numpy as np
from numba import types

_LIBRARY = ctypes.CDLL(str(next(Path(mujoco.__file__).parent.glob("libmujoco.so*"))))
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


MJ_STEP = _Function("mj_step", types.void(types.intp, types.intp))  # (model, data)
MJ_GETSTATE = _Function("mj_getState", types.void(types.intp, types.intp, types.uintp, types.int32))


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
