"""Gait parameter spaces: names, units, bounds and defaults, as data both sides read.

The base station searches a space without knowing what the numbers mean; the robot agent validates every
candidate against the same space before it moves a joint. A space is immutable and knows how to turn a
parameter mapping into a vector in its own order and back.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from protocol.errors import ProtocolError


@dataclass(frozen=True)
class Parameter:
    """One gait parameter: SI unit, closed bounds [low, high] and the hand-tuned default."""

    name: str
    unit: str
    low: float
    high: float
    default: float
    doc: str

    def __post_init__(self) -> None:
        if not self.low <= self.default <= self.high:
            raise ValueError(f"{self.name}: default {self.default} outside [{self.low}, {self.high}]")


@dataclass(frozen=True)
class GaitSpace:
    """An ordered set of parameters for one gait kind (the walk engine that interprets them)."""

    kind: str
    parameters: tuple[Parameter, ...]

    @cached_property
    def names(self) -> tuple[str, ...]:
        return tuple(p.name for p in self.parameters)

    @property
    def lows(self) -> np.ndarray:
        return np.array([p.low for p in self.parameters])

    @property
    def highs(self) -> np.ndarray:
        return np.array([p.high for p in self.parameters])

    @property
    def defaults(self) -> dict[str, float]:
        return {p.name: p.default for p in self.parameters}

    def __len__(self) -> int:
        return len(self.parameters)

    def parameter(self, name: str) -> Parameter:
        for p in self.parameters:
            if p.name == name:
                return p
        raise ProtocolError(f"unknown {self.kind} gait parameter {name!r}; known: {', '.join(self.names)}")

    def validate(self, params: Mapping[str, object]) -> dict[str, float]:
        """Return the parameters as floats in space order, or raise ProtocolError naming the first bad one.

        Every parameter must be present, numeric, finite and within its bounds; unknown names are refused.
        """
        if not isinstance(params, Mapping):
            raise ProtocolError(f"{self.kind} gait parameters must be a mapping, got {type(params).__name__}")
        unknown = sorted(set(map(str, params)) - set(self.names))
        if unknown:
            raise ProtocolError(
                f"unknown {self.kind} gait parameter {unknown[0]!r}; known: {', '.join(self.names)}"
            )
        out: dict[str, float] = {}
        for p in self.parameters:
            if p.name not in params:
                raise ProtocolError(
                    f"missing {self.kind} gait parameter {p.name!r} ({p.unit}, allowed [{p.low}, {p.high}])"
                )
            value = params[p.name]
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise ProtocolError(
                    f"{p.name} must be a number in [{p.low}, {p.high}] {p.unit}, got {value!r}"
                )
            try:
                value = float(value)
            except OverflowError:
                value = math.inf
            if not math.isfinite(value) or not p.low <= value <= p.high:
                raise ProtocolError(f"{p.name} must be in [{p.low}, {p.high}] {p.unit}, got {value!r}")
            out[p.name] = value
        return out

    def to_vector(self, params: Mapping[str, object]) -> np.ndarray:
        """Validated parameters as a float vector in space order."""
        return np.array(list(self.validate(params).values()))

    def from_vector(self, vector: np.ndarray) -> dict[str, float]:
        """A vector in space order as a parameter mapping; ProtocolError (validate's) unless every value is
        finite and within its bounds."""
        vector = np.asarray(vector, dtype=float)
        if vector.shape != (len(self),):
            raise ProtocolError(
                f"{self.kind} gait vector must have {len(self)} entries, got shape {vector.shape}"
            )
        params = dict(zip(self.names, vector.tolist(), strict=True))
        lows, highs = self._bounds
        if not bool(np.all((vector >= lows) & (vector <= highs))):  # NaN fails too
            self.validate(params)  # raises, naming the first bad parameter
        return params

    @cached_property
    def _bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """(lows, highs) as arrays, computed once (a base station converts thousands of vectors)."""
        return self.lows, self.highs

    def clip(self, vector: np.ndarray) -> np.ndarray:
        """The vector with every entry clipped into its bounds."""
        return np.clip(np.asarray(vector, dtype=float), self.lows, self.highs)

    def scaled(
        self,
        length_scale: float,
        defaults: Mapping[str, float] | None = None,
        bounds: Mapping[str, tuple[float, ...]] | None = None,
    ) -> GaitSpace:
        """This space for a robot ``length_scale`` times this one's size, dynamically similar (equal Froude
        number): lengths (m) scale by k, times (s) by sqrt(k), frequencies (Hz) by 1/sqrt(k), the rest stay.
        A parameter in ``defaults`` gets that default, its range shifted with it; one in ``bounds`` gets
        (low, high) or (low, high, default) as given. ProtocolError for an unknown name or a bad range."""
        k = float(length_scale)
        if not (math.isfinite(k) and k > 0):
            raise ProtocolError(f"length_scale must be a positive number, got {length_scale!r}")
        defaults, bounds = dict(defaults or {}), dict(bounds or {})
        for name in [*defaults, *bounds]:
            self.parameter(name)  # names the known parameters if this one is unknown
        factor = {"m": k, "s": math.sqrt(k), "Hz": 1.0 / math.sqrt(k)}
        out = []
        for p in self.parameters:
            f = factor.get(p.unit, 1.0)
            default = defaults.get(p.name, p.default * f)
            shift = default - p.default * f  # 0.0 when nothing moves: the bounds stay bit for bit
            low, high = p.low * f + shift, p.high * f + shift
            if p.name in bounds:
                low, high, *given = bounds[p.name]
                default = given[0] if given else min(max(default, low), high)
            try:
                out.append(Parameter(p.name, p.unit, low, high, default, p.doc))
            except ValueError as exc:
                raise ProtocolError(f"{self.kind} gait space scaled by {k:g}: {exc}") from None
        return GaitSpace(self.kind, tuple(out))

    def to_dict(self) -> dict:
        """The space as plain data (JSON): kind and parameters with unit, low, high, default, doc."""
        return {"kind": self.kind, "parameters": [vars(p).copy() for p in self.parameters]}

    @classmethod
    def from_dict(cls, data: Mapping) -> GaitSpace:
        """A space from ``to_dict``'s data; ProtocolError if it is malformed."""
        try:
            params = tuple(Parameter(**dict(p)) for p in data["parameters"])
            return cls(str(data["kind"]), params)
        except (KeyError, TypeError, ValueError) as exc:
            raise ProtocolError(f"malformed gait space: {exc}") from None


# The foot-locus trot of seed 000 (Fig. 2), in the spirit of the UNSW PWalk and Kohl-Stone walks.
# Foot positions are relative to the shoulder (front) or hip (rear) joint, in the body frame: x forward,
# y outward from the body's centre line, z up. Defaults are the project's hand-tuned gait (about 27 cm/s).
LOCUS = GaitSpace(
    kind="locus",
    parameters=(
        Parameter("period_s", "s", 0.25, 1.0, 0.45, "time for one full locus (two steps of a trot)"),
        Parameter("stride_m", "m", 0.0, 0.12, 0.065, "length of the stance stroke along x"),
        Parameter(
            "front_lift_m", "m", 0.0, 0.05, 0.022, "height of the front feet's swing above the stance line"
        ),
        Parameter(
            "rear_lift_m", "m", 0.0, 0.05, 0.022, "height of the rear feet's swing above the stance line"
        ),
        Parameter("front_x_m", "m", -0.04, 0.07, 0.02, "centre of the front locus, forward of the shoulder"),
        Parameter("rear_x_m", "m", -0.07, 0.04, -0.02, "centre of the rear locus, forward of the hip"),
        Parameter("front_y_m", "m", -0.01, 0.04, 0.01, "front feet outward of the shoulder"),
        Parameter("rear_y_m", "m", -0.01, 0.04, 0.005, "rear feet outward of the hip"),
        Parameter("front_height_m", "m", 0.06, 0.13, 0.10, "shoulder height above the stance line"),
        Parameter("rear_height_m", "m", 0.06, 0.14, 0.105, "hip height above the stance line"),
        Parameter("duty_factor", "1", 0.35, 0.8, 0.5, "fraction of the period a foot is on the ground"),
        Parameter(
            "locus_shape", "1", 0.0, 1.0, 0.3, "swing shape: 0 half-ellipse-like arc, 1 rounded rectangle"
        ),
    ),
)

# The coordinated Matsuoka CPG of seed 001 on the quadruped (robot_agent.cpg.quadruped): per leg a fore-aft
# trajectory summed from two oscillators (the gait's frequency and three times it) and a lift oscillator, all
# coordinated by a main oscillator with trot phase offsets; body pitch and roll fed back into them. Foot
# positions as in LOCUS. Defaults: a hand-tuned CPG trot of the geometry of LOCUS's defaults, its feedback
# gains and K chosen on benchmarks/cpg_push.py (recovery from sideways pushes).
CPG = GaitSpace(
    kind="cpg",
    parameters=(
        Parameter(
            "frequency_hz", "Hz", 1.0, 4.0, 2.2, "main oscillator frequency: full trot cycles per second"
        ),
        Parameter("stride_m", "m", 0.0, 0.12, 0.065, "fore-aft foot travel, peak to peak"),
        Parameter(
            "harmonic",
            "1",
            0.0,
            0.2,
            0.111,
            "third-harmonic oscillator's share of the fore-aft travel (1/9: a triangle)",
        ),
        Parameter("front_lift_m", "m", 0.0, 0.05, 0.022, "height of the front feet's swing"),
        Parameter("rear_lift_m", "m", 0.0, 0.05, 0.022, "height of the rear feet's swing"),
        Parameter(
            "front_x_m", "m", -0.04, 0.07, 0.02, "centre of the front feet's travel, forward of the shoulder"
        ),
        Parameter(
            "rear_x_m", "m", -0.07, 0.04, -0.02, "centre of the rear feet's travel, forward of the hip"
        ),
        Parameter("front_y_m", "m", -0.01, 0.04, 0.01, "front feet outward of the shoulder"),
        Parameter("rear_y_m", "m", -0.01, 0.04, 0.005, "rear feet outward of the hip"),
        Parameter("front_height_m", "m", 0.06, 0.13, 0.10, "shoulder height above the stance line"),
        Parameter("rear_height_m", "m", 0.06, 0.14, 0.105, "hip height above the stance line"),
        Parameter(
            "lift_threshold",
            "1",
            -0.5,
            0.5,
            0.0,
            "lift oscillator output below which a foot stays down (eq. 12)",
        ),
        Parameter(
            "lift_phase_rad", "rad", 1.0, 2.2, 1.5708, "lead of each lift oscillator over its fore-aft one"
        ),
        Parameter(
            "hind_phase_rad", "rad", -0.5, 0.5, 0.0, "lag of each hind leg behind its diagonal fore leg"
        ),
        Parameter("coupling_k", "1", 0.2, 4.0, 1.5, "K of eq. 7: gain of the coordination error feedback"),
        Parameter(
            "pitch_gain", "1/rad", -5.0, 5.0, -2.0, "body pitch (nose down) fed into the fore-aft oscillators"
        ),
        Parameter("roll_gain", "1/rad", -5.0, 5.0, -2.0, "body roll (left up) fed into the lift oscillators"),
    ),
)

# Seed 001's biped (robot_agent.biped.gait): four coordinated oscillators make the stance hip's x (O1, the
# main one) and y (O2) and the swing foot's x (O3) and height (O4, above eq. 12's threshold) in the stance
# ankle's frame. The search tunes the sensory feedback: body pitch (nose down) into every oscillator, roll
# (left side up) into O2, each through its own gain. The gait itself (frequency, amplitudes) is fixed
# (robot_agent.biped.gait). Defaults: every gain 0, no feedback, with which the biped falls (seed 001, Fig.
# 16). Bounds from one-gain scans around a walking gait (roll gain 2.5): within them each pitch gain alone
# walked 30 s in nearly every trial; the main oscillator's is bounded tightest (beyond +0.1 it began to
# fall: its phase estimate, eqs. 8-10, sets every other oscillator's reference and the support switching).
# Roll gains from 1.5 to 5 walked, below 1.5 the biped fell as without feedback.
BIPED = GaitSpace(
    kind="biped",
    parameters=(
        Parameter("pitch_hip_x", "1/rad", -0.25, 0.25, 0.0, "body pitch fed into O1, the stance hip's x"),
        Parameter("pitch_hip_y", "1/rad", -1.0, 1.0, 0.0, "body pitch fed into O2, the stance hip's y"),
        Parameter("pitch_foot_x", "1/rad", -1.0, 1.0, 0.0, "body pitch fed into O3, the swing foot's x"),
        Parameter("pitch_foot_z", "1/rad", -1.0, 1.0, 0.0, "body pitch fed into O4, the swing foot's z"),
        Parameter("roll_hip_y", "1/rad", -5.0, 5.0, 0.0, "body roll fed into O2, the stance hip's y"),
    ),
)

GAIT_SPACES: dict[str, GaitSpace] = {LOCUS.kind: LOCUS, CPG.kind: CPG, BIPED.kind: BIPED}


def gait_space(kind: str) -> GaitSpace:
    """The space of one gait kind, or ProtocolError listing the known kinds."""
    try:
        return GAIT_SPACES[kind]
    except KeyError:
        raise ProtocolError(f"unknown gait kind {kind!r}; known: {', '.join(GAIT_SPACES)}") from None
