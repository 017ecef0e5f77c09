"""The RoboCup 4-legged league field of the 2005-2007 rules, as MJCF.

Field coordinates: origin at the centre spot, x towards the yellow goal, y to the left seen from the sky-blue
goal, z up; metres. Every landmark a vision system looks for is a named geom with a flat colour distinct
enough for colour segmentation (carpet green, line white, goal yellow and sky-blue, beacon pink, ball orange).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

# Colours (RGB in [0, 1]): chosen far apart in hue so that a colour table can separate them.
CARPET_RGB = (0.12, 0.50, 0.16)
LINE_RGB = (0.97, 0.97, 0.97)
YELLOW_RGB = (0.96, 0.84, 0.08)
SKYBLUE_RGB = (0.28, 0.68, 0.96)
PINK_RGB = (0.96, 0.36, 0.66)
BEACON_WHITE_RGB = (0.92, 0.92, 0.92)
BALL_RGB = (1.00, 0.45, 0.00)
SURROUND_RGB = (0.45, 0.45, 0.45)

LINE_LENGTH_X = 5.40  # between the goal lines, m
LINE_WIDTH_Y = 3.60  # between the side lines, m
LINE_WIDTH = 0.025  # painted line width, m
CARPET_X = 6.00
CARPET_Y = 4.00
CENTRE_CIRCLE_RADIUS = 0.18  # the circle is 36 cm across
GOAL_BOX_WIDTH = 1.30  # along y, m
GOAL_BOX_DEPTH = 0.65  # along x from the goal line, m
GOAL_WIDTH = 0.80
GOAL_DEPTH = 0.30
GOAL_HEIGHT = 0.30
GOAL_WALL = 0.02  # thickness of the goal's walls, m
BEACON_RADIUS = 0.05
BEACON_OFFSET_Y = 0.15  # outside the side lines, m
BEACON_X = 1.35  # either side of the halfway line, m
BEACON_BAND_HEIGHT = 0.10
BEACON_BASE_HEIGHT = 0.20  # white base under the two bands: 40 cm in all
BALL_RADIUS = 0.042


@dataclass(frozen=True)
class Beacon:
    """A two-band beacon: its name, field position (m) and band colours from the top down."""

    name: str
    x: float
    y: float
    top: str
    bottom: str


HALF_X = LINE_LENGTH_X / 2
HALF_Y = LINE_WIDTH_Y / 2
_BEACON_Y = HALF_Y + BEACON_OFFSET_Y

# Each beacon is unique: the goal colour of its half, above or below pink, depending on the side.
BEACONS = (
    Beacon("beacon_yellow_left", BEACON_X, _BEACON_Y, "pink", "yellow"),
    Beacon("beacon_yellow_right", BEACON_X, -_BEACON_Y, "yellow", "pink"),
    Beacon("beacon_skyblue_left", -BEACON_X, _BEACON_Y, "pink", "skyblue"),
    Beacon("beacon_skyblue_right", -BEACON_X, -_BEACON_Y, "skyblue", "pink"),
)

COLOURS = {
    "carpet": CARPET_RGB,
    "line": LINE_RGB,
    "yellow": YELLOW_RGB,
    "skyblue": SKYBLUE_RGB,
    "pink": PINK_RGB,
    "beacon_white": BEACON_WHITE_RGB,
    "ball": BALL_RGB,
}

# Goal mouths: the centre of each goal line, with the goal extending away from the field.
GOALS = {"yellow": (HALF_X, 0.0), "skyblue": (-HALF_X, 0.0)}


def _rgba(rgb: tuple[float, float, float]) -> str:
    return f"{rgb[0]} {rgb[1]} {rgb[2]} 1"


def _line(name: str, x0: float, y0: float, x1: float, y1: float) -> str:
    """A painted line from (x0, y0) to (x1, y1) as a flat box that nothing collides with."""
    length = math.hypot(x1 - x0, y1 - y0) + LINE_WIDTH
    yaw = math.atan2(y1 - y0, x1 - x0)
    cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
    return (
        f'<geom name="{name}" type="box" size="{length / 2:.5f} {LINE_WIDTH / 2} 0.0005" '
        f'pos="{cx:.5f} {cy:.5f} 0.0005" euler="0 0 {yaw:.6f}" material="gaitevo_line" '
        'contype="0" conaffinity="0"/>'
    )


def straight_lines() -> list[tuple[str, float, float, float, float]]:
    """Every straight painted line as (name, x0, y0, x1, y1) in field coordinates, m: the rules' layout."""
    segs = [
        ("line_side_left", -HALF_X, HALF_Y, HALF_X, HALF_Y),
        ("line_side_right", -HALF_X, -HALF_Y, HALF_X, -HALF_Y),
        ("line_goal_yellow", HALF_X, -HALF_Y, HALF_X, HALF_Y),
        ("line_goal_skyblue", -HALF_X, -HALF_Y, -HALF_X, HALF_Y),
        ("line_halfway", 0.0, -HALF_Y, 0.0, HALF_Y),
    ]
    for goal, sign in (("yellow", 1.0), ("skyblue", -1.0)):
        front = sign * (HALF_X - GOAL_BOX_DEPTH)
        w = GOAL_BOX_WIDTH / 2
        segs += [
            (f"line_box_{goal}_front", front, -w, front, w),
            (f"line_box_{goal}_left", front, w, sign * HALF_X, w),
            (f"line_box_{goal}_right", front, -w, sign * HALF_X, -w),
        ]
    return segs


def line_segments(circle_chords: int = 24) -> list[tuple[str, float, float, float, float]]:
    """Every painted line as (name, x0, y0, x1, y1), m, the centre circle as ``circle_chords`` chords: for
    drawing maps (the rendered field paints the circle as a ring, see _centre_circle)."""
    segs = straight_lines()
    r = CENTRE_CIRCLE_RADIUS
    for i in range(circle_chords):
        a0, a1 = 2 * math.pi * i / circle_chords, 2 * math.pi * (i + 1) / circle_chords
        segs.append(
            (f"line_circle_{i}", r * math.cos(a0), r * math.sin(a0), r * math.cos(a1), r * math.sin(a1))
        )
    return segs


def _centre_circle() -> list[str]:
    """The centre circle as a white disc under a carpet-coloured one: a 2.5 cm ring in two geoms (24 chord
    boxes cost a third of a head-camera frame on the CPU). Both lie below the straight lines' top (1 mm), so
    the halfway line runs across."""
    r, w = CENTRE_CIRCLE_RADIUS, LINE_WIDTH / 2
    return [
        f'<geom name="line_circle" type="cylinder" size="{r + w} 0.0002" pos="0 0 0.0002" '
        'material="gaitevo_line" '
        'contype="0" conaffinity="0"/>',
        f'<geom name="circle_inside" type="cylinder" size="{r - w} 0.0002" pos="0 0 0.0005" '
        'material="gaitevo_carpet" contype="0" conaffinity="0"/>',
    ]


def _goal(colour: str, sign: float) -> list[str]:
    """Back wall, two side walls and a crossbar, in the goal's colour, behind the goal line."""
    x_mouth = sign * HALF_X
    x_back = sign * (HALF_X + GOAL_DEPTH)
    half_w, t, h = GOAL_WIDTH / 2, GOAL_WALL / 2, GOAL_HEIGHT / 2
    xc = (x_mouth + x_back) / 2
    parts = [
        (f"goal_{colour}_back", x_back + sign * t, 0.0, t, half_w + 2 * t, h),
        (f"goal_{colour}_left", xc, half_w + t, GOAL_DEPTH / 2, t, h),
        (f"goal_{colour}_right", xc, -half_w - t, GOAL_DEPTH / 2, t, h),
    ]
    geoms = [
        f'<geom name="{name}" type="box" size="{sx} {sy} {sz}" pos="{x} {y} {h}" '
        f'material="gaitevo_{colour}"/>'
        for name, x, y, sx, sy, sz in parts
    ]
    geoms.append(
        f'<geom name="goal_{colour}_bar" type="box" size="{GOAL_DEPTH / 2} {half_w + 2 * t} {t}" '
        f'pos="{xc} 0 {GOAL_HEIGHT + t}" material="gaitevo_{colour}"/>'
    )
    return geoms


def _beacon(b: Beacon) -> list[str]:
    """A cylinder: white base, then the bottom band, then the top band."""
    r, base, band = BEACON_RADIUS, BEACON_BASE_HEIGHT, BEACON_BAND_HEIGHT
    return [
        f'<geom name="{b.name}_base" type="cylinder" size="{r} {base / 2}" pos="{b.x} {b.y} {base / 2}" '
        f'material="gaitevo_beacon_white"/>',
        f'<geom name="{b.name}_bottom" type="cylinder" size="{r} {band / 2}" '
        f'pos="{b.x} {b.y} {base + band / 2}" material="gaitevo_{b.bottom}"/>',
        f'<geom name="{b.name}_top" type="cylinder" size="{r} {band / 2}" '
        f'pos="{b.x} {b.y} {base + 1.5 * band}" material="gaitevo_{b.top}"/>',
    ]


def field_assets() -> str:
    """The materials the field uses (flat colours, no texture: textures cost render time on the CPU)."""
    mats = [
        f'<material name="gaitevo_{n}" rgba="{_rgba(c)}" specular="0" shininess="0"/>'
        for n, c in COLOURS.items()
    ]
    mats.append(f'<material name="gaitevo_surround" rgba="{_rgba(SURROUND_RGB)}" specular="0"/>')
    return "\n".join(mats)


def field_body(ball: bool = False, ball_pos: tuple[float, float] = (0.0, 0.0)) -> str:
    """The static field (carpet, lines, goals, beacons) and optionally a free ball, as worldbody MJCF."""
    # A plane's third size is its render grid spacing: a fine grid (0.05 m) costs over 2 ms a frame on the
    # CPU, one quad per metre costs nothing visible with the flat headlight.
    geoms = [
        f'<geom name="carpet" type="plane" size="{CARPET_X / 2} {CARPET_Y / 2} 1" material="gaitevo_carpet" '
        f'condim="3" friction="1.0 0.005 0.0001"/>',
        '<geom name="surround" type="plane" size="8 7 1" pos="0 0 -0.002" material="gaitevo_surround" '
        'contype="0" conaffinity="0"/>',
    ]
    geoms += [_line(*seg) for seg in straight_lines()] + _centre_circle()
    geoms += _goal("yellow", 1.0) + _goal("skyblue", -1.0)
    for b in BEACONS:
        geoms += _beacon(b)
    if ball:
        geoms.append(
            f'<body name="ball" pos="{ball_pos[0]} {ball_pos[1]} {BALL_RADIUS}"><freejoint name="ball"/>'
            f'<geom name="ball" type="sphere" size="{BALL_RADIUS}" mass="0.05" material="gaitevo_ball" '
            f'condim="6" friction="0.8 0.01 0.001"/></body>'
        )
    return "\n".join(geoms)
