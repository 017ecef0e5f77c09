"""Courses: what a trial's walk is measured over, when it ends, and what its speed is.

A course is told where the robot believes it is and where it truly is ((x, y) in m, field coordinates) at
every control step once the ramp-in is over; the first such step marks the start. ``update`` says whether
the walk goes on (None), is finished ("finished") or is cut ("course": out of its lane, "hopeless": it can
no longer beat must_beat_m_s); ``speeds(cut)`` gives the (believed, true) speed in m/s. Two courses:

- ``DistanceCourse`` (seed 000's fitness, V = S / t): ``course_m`` along the starting heading; finished when
  the robot believes it has crossed the finish line, its speed the course over the time it took (the
  crossing interpolated between control steps); cut short, its progress over the time walked. Hopeless once
  its time on the course exceeds ``course_m / must_beat_m_s``. Out of time, it is cut "time".
- ``FixedTimeWalk`` (seed 001's biped): the walk lasts until the time limit; its speed is the progress over
  the fixed walk time (time limit less ramp), also when cut, so among cut walks the one that went further
  ranks higher. A walk of fixed time cannot be known to be hopeless before its end, so must_beat_m_s never
  cuts it; running out of time is how it ends, not a cut.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod

import numpy as np

from protocol import TrialSettings


def along_across(position, mark: tuple[float, float], heading: tuple[float, float]) -> tuple[float, float]:
    """(along, across) from ``mark`` to ``position`` (x, y), m, for a course along the unit ``heading``
    (across: positive to the left). Plain floats: it runs at every control step."""
    dx, dy = float(position[0]) - mark[0], float(position[1]) - mark[1]
    return dx * heading[0] + dy * heading[1], dy * heading[0] - dx * heading[1]


class Course(ABC):
    """A course along ``heading`` (a unit (x, y) vector) with a lane ``half_width_m`` each side."""

    timeout_cut: str | None = "time"  # the cut reason of a walk the time limit ends

    def __init__(self, settings: TrialSettings, heading: np.ndarray, half_width_m: float) -> None:
        self.settings, self.half_width_m = settings, half_width_m
        self.heading = float(heading[0]), float(heading[1])
        self.mark: tuple[float, float] | None = None  # believed start position, m
        self.true_mark: tuple[float, float] | None = None
        self.t_mark = 0.0
        self.previous = (0.0, 0.0, 0.0)  # the last step's (time s, believed progress m, true progress m)

    @property
    def started(self) -> bool:
        return self.mark is not None

    def start(self, t: float, believed, true) -> None:
        """Mark the start at walk time t (s)."""
        self.mark = float(believed[0]), float(believed[1])
        self.true_mark = float(true[0]), float(true[1])
        self.t_mark, self.previous = t, (t, 0.0, 0.0)

    def update(self, t: float, believed, true) -> str | None:
        """After a control step at walk time t: None to go on, "finished", or a cut reason."""
        along, across = along_across(believed, self.mark, self.heading)
        true_along, _ = along_across(true, self.true_mark, self.heading)
        if self._finished(t, along, true_along):
            return "finished"
        self.previous = (t, along, true_along)
        if abs(across) > self.half_width_m:
            return "course"
        return "hopeless" if self._hopeless(t) else None

    def _finished(self, t: float, along: float, true_along: float) -> bool:
        """Whether this step ends the walk finished; never, unless the course has a finish."""
        return False

    def _hopeless(self, t: float) -> bool:
        """Whether the walk can no longer beat must_beat_m_s; never known, unless the course can tell."""
        return False

    @abstractmethod
    def speeds(self, cut: str | None) -> tuple[float, float]:
        """(believed, true) speed, m/s, of a walk that ended so (cut None: finished)."""


class DistanceCourse(Course):
    """``settings.course_m`` along the heading (see the module docstring)."""

    def __init__(self, settings: TrialSettings, heading: np.ndarray, half_width_m: float) -> None:
        super().__init__(settings, heading, half_width_m)
        must_beat = settings.must_beat_m_s
        self.deadline_s = settings.course_m / must_beat if must_beat and must_beat > 0 else math.inf
        self.finish: tuple[tuple[float, float, float], tuple[float, float, float]] | None = None

    def _finished(self, t: float, along: float, true_along: float) -> bool:
        if along < self.settings.course_m:
            return False
        self.finish = (self.previous, (t, along, true_along))
        return True

    def _hopeless(self, t: float) -> bool:
        return t - self.t_mark > self.deadline_s

    def speeds(self, cut: str | None) -> tuple[float, float]:
        """Over the interpolated finish crossing if there was one, else over the progress made."""
        if not self.started:
            return 0.0, 0.0  # cut before the course began: no progress to speak of
        course_m = self.settings.course_m
        if self.finish is not None:
            (t_a, s_a, st_a), (t_b, s_b, st_b) = self.finish
            frac = (course_m - s_a) / (s_b - s_a) if s_b > s_a else 1.0
            elapsed = t_a + frac * (t_b - t_a) - self.t_mark
            return course_m / elapsed, (st_a + frac * (st_b - st_a)) / elapsed
        t, along, true_along = self.previous
        elapsed = t - self.t_mark
        return (along / elapsed, true_along / elapsed) if elapsed > 0 else (0.0, 0.0)


class FixedTimeWalk(Course):
    """A walk of ``time_limit_s - ramp_s`` (see the module docstring)."""

    timeout_cut = None

    def speeds(self, cut: str | None) -> tuple[float, float]:
        walk_s = self.settings.time_limit_s - self.settings.ramp_s
        if walk_s <= 0:
            return 0.0, 0.0
        _, along, true_along = self.previous
        return along / walk_s, true_along / walk_s


COURSES = {"distance": DistanceCourse, "fixed_time": FixedTimeWalk}  # by protocol.COURSES' names
