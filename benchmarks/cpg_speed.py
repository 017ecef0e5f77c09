"""Real-time factor of a trial without camera on one core, CPG engine against the locus engine, and what the
CPG engine costs per 8 ms control step.

Usage: python benchmarks/cpg_speed.py [--repeats N] [--walk-s S]

As benchmarks/trial_speed.py: the process pins itself to one CPU; the factor is simulated time (walk and
settling) over the trial's time, here both wall-clock and the process's CPU time (the CPU figure does not
count time lost to other processes on a busy machine). The issue asks for well over 50x.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import statistics
import time

import numpy as np

from protocol import gait_space
from robot_agent.cpg.quadruped import CpgGait
from robot_agent.robots import robot
from robot_agent.trial import Trial
from sim_field import Sensors

TARGET = 50.0


def real_time_factors(kind: str, repeats: int, walk_s: float) -> tuple[float, float]:
    """Median (wall, CPU) real-time factors over ``repeats`` trials of the kind's default gait."""
    ers7 = robot("ers7")
    settings = ers7.settings("true", course_m=10.0, time_limit_s=walk_s)
    trial = Trial(ers7, layout=dataclasses.replace(ers7.layout, half_width_m=5.0 * ers7.scale))
    params = gait_space(kind).defaults
    trial.walk(kind, params, settings)  # warm up (calibration caches)
    wall, cpu = [], []
    for seed in range(repeats):
        started = time.process_time()
        result = trial.walk(kind, params, settings.replace(seed=seed))
        simulated = result.duration_s + trial.layout.settle_s
        wall.append(simulated / result.wall_s)
        cpu.append(simulated / (time.process_time() - started))
    return statistics.median(wall), statistics.median(cpu)


def step_cost_us(steps: int = 2000) -> float:
    """CPU microseconds per ``targets`` call of the default CPG gait (oscillators, feedback and IK)."""
    engine = CpgGait(gait_space("cpg").defaults, robot("ers7"))
    engine.start(np.arange(1, steps + 1) * 0.008, np.ones(steps))
    level = Sensors(
        0.0, np.zeros((4, 3)), np.zeros(3), np.array([0.0, 0.0, 9.81]), np.zeros(3), np.zeros(4, bool)
    )
    started = time.process_time()
    for step in range(steps):
        engine.targets(step, level)
    return 1e6 * (time.process_time() - started) / steps


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--walk-s", type=float, default=10.0)
    args = parser.parse_args()
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})
    print(f"trial real-time factor on one core, no camera ({args.repeats} trials of {args.walk_s:.0f} s)")
    print(f"{'engine':>7} {'wall':>8} {'cpu':>8} {'target':>7}")
    for kind in ("locus", "cpg"):
        wall, cpu = real_time_factors(kind, args.repeats, args.walk_s)
        verdict = "ok" if cpu >= TARGET else "MISSED"
        print(f"{kind:>7} {wall:7.1f}x {cpu:7.1f}x {TARGET:6.0f}x  {verdict}")
    print(f"CPG engine: {step_cost_us():.0f} us of CPU per 8 ms control step")


if __name__ == "__main__":
    main()
