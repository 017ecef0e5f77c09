"""Gait files: one gait (its kind and parameters) and, for a run's best gait, the trial it was measured on.

The one owner of the format: the base station's run directory writes best_gait.json with
``GaitFile.to_json`` (basestation.run_dir), and ``robot-agent trial --gait FILE`` reads it with
``GaitFile.read``, so a replay walks exactly what the run measured (robot, course, time limit, fitness)
unless told otherwise. As JSON:

    {"gait_kind": "locus", "params": {"period_s": 0.45, ...},
     "trial": {TrialSettings fields} or null, "speed_m_s": 0.43 or null}

Two older shapes are read too: a flat map of parameters (its kind None unless the reader gives a default),
and best_gait.json
before protocol version 4, ``{"gait_kind", "params", "speed_m_s"}`` (no trial). The parameters are checked
here only as a map of names; the robot's gait space validates them (names, numbers, bounds, with their
units) where the gait is walked.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from protocol.errors import ProtocolError
from protocol.keys import check_id
from protocol.messages import MAX_PARAMS, NOMINAL_FIELD, TrialSettings

KEYS = ("gait_kind", "params", "trial", "speed_m_s")


@dataclass(frozen=True)
class GaitFile:
    """A gait (its kind None for a flat map of parameters, read without a default), and the trial it was
    measured on (None: not measured) with the speed measured (m/s)."""

    gait_kind: str | None
    params: dict[str, object]  # as read: the robot's gait space validates them
    trial: TrialSettings | None = None
    speed_m_s: float | None = None

    def to_json(self) -> bytes:
        """The file's bytes: indented JSON, ValueError if a number is not finite."""
        data = {
            "gait_kind": self.gait_kind,
            "params": dict(self.params),
            "trial": None if self.trial is None else self.trial.to_map(),
            "speed_m_s": self.speed_m_s,
        }
        try:
            return json.dumps(data, indent=2, allow_nan=False).encode()
        except ValueError as exc:
            raise ValueError(f"gait file is not JSON-serialisable: {exc}") from None

    @classmethod
    def from_data(cls, data: object, where: str, default_kind: str | None = None) -> GaitFile:
        """The gait file of parsed JSON; ProtocolError naming ``where`` and what is wrong."""
        if not isinstance(data, Mapping):
            raise ProtocolError(f"{where} must hold a JSON object, got {type(data).__name__}")
        if not isinstance(data.get("params"), Mapping):  # a flat map of parameters
            return cls(default_kind, _names(f"{where} parameters", data))
        unknown = sorted(set(map(str, data)) - set(KEYS))
        if unknown:
            raise ProtocolError(f"{where} has unknown key {unknown[0]!r}; its keys are {', '.join(KEYS)}")
        if "gait_kind" not in data and default_kind is None:
            raise ProtocolError(f"{where} has params but no gait_kind")
        kind = check_id(f"{where} gait_kind", data.get("gait_kind", default_kind))
        trial = data.get("trial")
        if trial is not None:
            if not isinstance(trial, Mapping):
                raise ProtocolError(f"{where} trial must be a TrialSettings map or null, got {trial!r}")
            # files written before protocol version 7 were walked on the nominal field
            trial = TrialSettings.from_map({"conditions": NOMINAL_FIELD, **trial}, f"{where} trial")
        speed = data.get("speed_m_s")
        if speed is not None and (
            isinstance(speed, bool) or not isinstance(speed, int | float) or not math.isfinite(speed)
        ):
            raise ProtocolError(f"{where} speed_m_s must be a finite number or null, got {speed!r}")
        params = _names(f"{where} params", data["params"])
        return cls(kind, params, trial, None if speed is None else float(speed))

    @classmethod
    def read(cls, path: str | Path, default_kind: str | None = None) -> GaitFile:
        """The gait file at path; ProtocolError for a missing or unreadable file, bad JSON or bad content."""
        where = f"gait file {str(path)!r}"
        try:
            text = Path(path).read_text(encoding="utf-8")
        except OSError as exc:
            raise ProtocolError(f"cannot read {where}: {exc.strerror}") from None
        except UnicodeDecodeError as exc:
            raise ProtocolError(f"{where} is not UTF-8 text: {exc.reason} at byte {exc.start}") from None
        try:
            data: Any = json.loads(text)
        except json.JSONDecodeError as exc:
            raise ProtocolError(f"{where} is not valid JSON: {exc}") from None
        except RecursionError:  # arrays or objects nested deeper than any gait file
            raise ProtocolError(f"{where} is nested too deeply to be a gait file") from None
        return cls.from_data(data, where, default_kind)


def _names(where: str, params: Mapping) -> dict:
    """The parameters as a dict, or ProtocolError unless they are at most MAX_PARAMS with text names."""
    if len(params) > MAX_PARAMS or not all(isinstance(k, str) for k in params):
        raise ProtocolError(f"{where} must be a map of at most {MAX_PARAMS} parameter names to numbers")
    return dict(params)
