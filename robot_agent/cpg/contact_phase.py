"""The walk's phase relation measured from the paw switches, as the robot itself can measure it.

Each leg's phase runs from 0 at one touch-down towards 1 at the next, at the pace of its last step. A trot
keeps fixed relations between the legs: the two diagonals (rh behind lf, lh behind rf) and the two diagonal
pairs (rf behind lf). Each relation is sampled at the later leg's touch-downs, as the earlier leg's phase
then; ``relation_errors`` gives each sample's distance (rad) from the walk's own relation before a
disturbance, and ``recovery_time`` how long after the disturbance those errors take to come back within a
tolerance and stay there.
"""

from __future__ import annotations

import math

import numpy as np

MIN_AIR_S = 0.024  # a touch-down counts after at least this long in the air (three control steps)
PAIRS = ((3, 0), (2, 1), (1, 0))  # (later, earlier) leg indices in LEGS order lf, rf, lh, rh


def touchdowns(times_s: np.ndarray, contact: np.ndarray, min_air_s: float = MIN_AIR_S) -> np.ndarray:
    """Times (s) at which one foot's contact (bool per time) begins after at least min_air_s in the air."""
    times_s, contact = np.asarray(times_s, dtype=float), np.asarray(contact, dtype=bool)
    out, air_since = [], -math.inf
    for k in range(1, len(times_s)):
        if contact[k] and not contact[k - 1] and times_s[k] - air_since >= min_air_s:
            out.append(times_s[k])
        if contact[k - 1] and not contact[k]:
            air_since = times_s[k]
    return np.array(out)


def relation_events(times_s: np.ndarray, contacts: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
    """For each of PAIRS (later leg a, earlier leg b): (times s, lags in cycles [0, 1)) at a's touch-downs,
    the lag being b's phase then: the time since b's last touch-down over b's last step (causal, as the
    robot can tell it). contacts (n, 4) bool."""
    downs = [touchdowns(times_s, contacts[:, leg]) for leg in range(contacts.shape[1])]
    out = []
    for a, b in PAIRS:
        td_a, td_b = downs[a], downs[b]
        k = np.searchsorted(td_b, td_a, side="right") - 1
        known = k >= 1
        at, kk = td_a[known], k[known]
        out.append((at, np.mod((at - td_b[kk]) / (td_b[kk] - td_b[kk - 1]), 1.0)))
    return out


def relation_errors(
    events: list[tuple[np.ndarray, np.ndarray]], reference_s: tuple[float, float]
) -> tuple[np.ndarray, np.ndarray]:
    """(times s, errors rad) of every relation event, sorted by time: each lag's distance from its circular
    mean over the events within reference_s (the walk's own relation before a disturbance)."""
    times, errors = [], []
    for at, lag in events:
        ref = (at >= reference_s[0]) & (at < reference_s[1])
        if not ref.any():
            raise ValueError(
                f"no touch-downs between {reference_s[0]} and {reference_s[1]} s to take a reference from"
            )
        angle = 2 * np.pi * lag
        mean = math.atan2(np.mean(np.sin(angle[ref])), np.mean(np.cos(angle[ref])))
        times.append(at)
        errors.append(np.abs(np.angle(np.exp(1j * (angle - mean)))))
    t, e = np.concatenate(times), np.concatenate(errors)
    order = np.argsort(t, kind="stable")
    return t[order], e[order]


def recovery_time(times_s: np.ndarray, errors: np.ndarray, after_s: float, tolerance_rad: float) -> float:
    """Seconds from after_s to the first relation event from which on every error is within tolerance_rad;
    inf if the last event is out of tolerance or no event comes after after_s."""
    later = times_s >= after_s
    if not later.any():
        return math.inf
    bad = later & (errors > tolerance_rad)
    if not bad.any():
        return float(times_s[later][0] - after_s)
    last_bad = np.flatnonzero(bad)[-1]
    if last_bad == len(times_s) - 1:
        return math.inf
    return float(times_s[last_bad + 1] - after_s)
