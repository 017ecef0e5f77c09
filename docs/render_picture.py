"""Render the README's picture: the robot walking on the field, and what its head camera sees.

Usage: python docs/render_picture.py [OUT.png]   (default docs/robot_on_field.png)
"""

from __future__ import annotations

import dataclasses
import sys
from pathlib import Path

import imageio.v3 as iio
import numpy as np

import sim_field  # noqa: F401  (selects offscreen rendering before mujoco loads)
from protocol import LOCUS
from robot_agent.robots import robot
from robot_agent.trial import Trial
from sim_field.camera import FollowCamera, HeadCamera


def main() -> None:
    out = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(__file__).with_name("robot_on_field.png")
    ers7 = robot("ers7")
    trial = Trial(ers7, layout=dataclasses.replace(ers7.layout, start=(0.3, 0.8, 0.75)))
    settings = ers7.settings(time_limit_s=2.0, course_m=5.0)
    shots: dict[str, np.ndarray] = {}

    def grab(world, t):
        if "follow" not in shots and t >= 1.8:
            with FollowCamera(world, 640, 400, distance_m=1.0, azimuth_deg=170, elevation_deg=-16) as cam:
                shots["follow"] = cam.frame()
            with HeadCamera(world) as cam:
                shots["head"] = cam.frame()

    trial.walk("locus", LOCUS.defaults, settings, on_control_step=grab)
    picture = shots["follow"].copy()
    head = shots["head"]
    h, w = head.shape[:2]
    picture[8 : 8 + h + 4, -w - 12 : -8] = 255  # white frame around the inset
    picture[10 : 10 + h, -w - 10 : -10] = head
    iio.imwrite(out, picture)
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
