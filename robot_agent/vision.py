"""What the robot sees: colour segmentation of the head-camera image and landmark observations.

As on a RoboCup Aibo, every pixel goes through a colour table (RGB quantised to 5 bits a channel) that names
its field colour; connected blobs of goal and beacon colours become landmarks. A beacon is a pink blob
stacked on (or under) a goal-coloured blob of the same width, identified by which colour is on top; a goal is
a large goal-coloured blob that is not part of a beacon. For each landmark the camera model (field of view,
resolution and the head's joint angles) gives a bearing in the body frame and a distance from the blob's
apparent size.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from sim_field import ProfileWorld, field
from sim_field.camera import HEAD_CAMERA_PX
from sim_field.jit import njit

# Colour classes of the table.
UNKNOWN, CARPET, WHITE, YELLOW, SKYBLUE, PINK, ORANGE = range(7)
CLASS_NAMES = ("unknown", "carpet", "white", "yellow", "skyblue", "pink", "orange")
_REFERENCE = {
    CARPET: field.CARPET_RGB,
    YELLOW: field.YELLOW_RGB,
    SKYBLUE: field.SKYBLUE_RGB,
    PINK: field.PINK_RGB,
    ORANGE: field.BALL_RGB,
}
# max distance in chromaticity (r, g, b over their sum) to a field colour; the dark carpet's chromaticity
# is the one that sensor noise moves most
CHROMA_TOLERANCE = {CARPET: 0.09, YELLOW: 0.05, SKYBLUE: 0.05, PINK: 0.05, ORANGE: 0.05}
MIN_BRIGHTNESS = 40  # darker pixels are unknown (0-255)
WHITE_MIN_BRIGHTNESS = 120
WHITE_MAX_SATURATION = 0.12  # (max - min) / max
MIN_BLOB_PIXELS = 6

BEACON_COLOURED_HEIGHT_M = 2 * field.BEACON_BAND_HEIGHT  # the two bands: what the colour table sees
GOAL_HEIGHT_M = field.GOAL_HEIGHT + field.GOAL_WALL  # walls plus crossbar

CameraPose = tuple[np.ndarray, np.ndarray]  # the camera's position (3,), m, and rotation (3, 3)
UP = np.array([0.0, 0.0, 1.0])  # the body's z axis: the vertical when the body is level


def _build_table() -> np.ndarray:
    """The colour table: class of every 5-bit-per-channel RGB cell, (32, 32, 32) uint8."""
    levels = (np.arange(32) * 8 + 4).astype(float)
    r, g, b = np.meshgrid(levels, levels, levels, indexing="ij")
    rgb = np.stack([r, g, b], axis=-1)
    total = rgb.sum(axis=-1, keepdims=True)
    chroma = rgb / total
    brightness = rgb.max(axis=-1)
    saturation = (brightness - rgb.min(axis=-1)) / brightness
    table = np.full(r.shape, UNKNOWN, dtype=np.uint8)
    best = np.full(r.shape, np.inf)
    for cls, ref in _REFERENCE.items():
        ref_chroma = np.asarray(ref) / sum(ref)
        dist = np.abs(chroma - ref_chroma).max(axis=-1)
        take = (dist < CHROMA_TOLERANCE[cls]) & (dist < best) & (brightness > MIN_BRIGHTNESS)
        table[take], best[take] = cls, dist[take]
    white = (saturation < WHITE_MAX_SATURATION) & (brightness > WHITE_MIN_BRIGHTNESS)
    table[white] = WHITE
    return table


COLOUR_TABLE = _build_table()
_FLAT_TABLE = COLOUR_TABLE.reshape(-1)


@njit
def _segment(frame: np.ndarray, table: np.ndarray) -> np.ndarray:
    height, width = frame.shape[0], frame.shape[1]
    classes = np.empty((height, width), np.uint8)
    for i in range(height):
        for j in range(width):
            r, g, b = np.int32(frame[i, j, 0]), np.int32(frame[i, j, 1]), np.int32(frame[i, j, 2])
            classes[i, j] = table[((r >> 3) << 10) | ((g >> 3) << 5) | (b >> 3)]
    return classes


def segment(frame: np.ndarray) -> np.ndarray:
    """Colour class of every pixel of an RGB uint8 frame (h, w, 3) -> (h, w) uint8 (compiled: a pixel
    loop costs a quarter of numpy's whole-frame passes)."""
    return _segment(frame, _FLAT_TABLE)


@dataclass(frozen=True)
class Blob:
    """A connected region of one colour: bounding box (pixel rows/columns, inclusive) and pixel count."""

    colour: int
    top: int
    bottom: int
    left: int
    right: int
    pixels: int

    @property
    def width(self) -> int:
        return self.right - self.left + 1

    @property
    def height(self) -> int:
        return self.bottom - self.top + 1

    @property
    def centre(self) -> tuple[float, float]:
        """(column, row) of the box centre, in pixel coordinates (0.5 = middle of the first pixel)."""
        return (self.left + self.right + 1) / 2, (self.top + self.bottom + 1) / 2


def _box(stats: np.ndarray, colour: int) -> Blob:
    count, top, bottom, left, right = stats
    return Blob(colour, int(top), int(bottom), int(left), int(right), int(count))


@njit
def _root(parent: np.ndarray, p: int) -> int:
    while parent[p] != p:
        parent[p] = parent[parent[p]]  # path halving
        p = parent[p]
    return p


@njit
def _join(parent: np.ndarray, label: int, neighbour: int) -> int:
    """Union of a pixel's provisional label (-1: none yet) with a labelled neighbour's: the smaller root
    wins, so a region's root is always the label of its first pixel in raster order."""
    if neighbour < 0:
        return label
    other = _root(parent, neighbour)
    if label < 0 or other == label:
        return other
    if other < label:
        parent[label] = other
        return other
    parent[other] = label
    return label


@njit
def _label(classes: np.ndarray, low: int, high: int) -> np.ndarray:
    """8-connected regions of the pixels whose class lies in [low, high], in the raster order of their
    first pixels (scipy.ndimage.label's order): one row per region, its pixel count, then for each class
    low..high its pixel count and bounding box (count, top, bottom, left, right; an empty class has count
    0).

    One pass gives each pixel of those classes a provisional label, joined (union-find) with its
    labelled neighbours to the left and in the row above, and adds it to its label's statistics; the
    rows above are forgotten, two rows of labels are all it keeps. Then each label's statistics are
    merged into its root's. The frame's other pixels (nearly all of it) cost a class test and a store.
    Labelling with a label per pixel of the frame cost three times as much on a vision trial's frames
    timed alone (0.12 against 0.04 ms a frame); in the trial, right after each frame's render has been
    through the caches, the change saves about 4% of a vision trial's CPU (paired trials)."""
    height, width = classes.shape
    columns = 1 + 5 * (high - low + 1)
    above = np.full(width, -1, np.int64)  # the labels of the row above (-1: not of those classes)
    here = np.empty(width, np.int64)
    parent = np.empty(64, np.int64)  # grown by doubling: a frame holds a few dozen labels
    stats = np.zeros((64, columns), np.int64)
    n = 0
    for i in range(height):
        left = -1
        for j in range(width):
            c = classes[i, j]
            if c < low or c > high:
                here[j] = left = -1
                continue
            label = _join(parent, -1, left)
            if j > 0:
                label = _join(parent, label, above[j - 1])
            label = _join(parent, label, above[j])
            if j + 1 < width:
                label = _join(parent, label, above[j + 1])
            if label < 0:
                if n == parent.size:
                    parent = np.concatenate((parent, np.empty(n, np.int64)))
                    stats = np.concatenate((stats, np.zeros((n, columns), np.int64)))
                label = parent[n] = n
                n += 1
            here[j] = left = label
            row, box = stats[label], 1 + 5 * (c - low)
            row[0] += 1
            if row[box] == 0:
                row[box + 1], row[box + 2], row[box + 3], row[box + 4] = i, i, j, j
            else:
                row[box + 1], row[box + 2] = min(row[box + 1], i), max(row[box + 2], i)
                row[box + 3], row[box + 4] = min(row[box + 3], j), max(row[box + 4], j)
            row[box] += 1
        above, here = here, above
    # roots in order become regions 0, 1, ... (moved down over labels already merged); the others merge
    region = np.empty(n, np.int64)
    regions = 0
    for k in range(n):
        root = _root(parent, k)
        if root == k:
            region[k] = regions
            stats[regions] = stats[k]
            regions += 1
            continue
        into, row = stats[region[root]], stats[k]
        into[0] += row[0]
        for box in range(1, columns, 5):
            if row[box] == 0:
                continue
            if into[box] == 0:
                into[box : box + 5] = row[box : box + 5]
                continue
            into[box] += row[box]
            into[box + 1], into[box + 2] = min(into[box + 1], row[box + 1]), max(into[box + 2], row[box + 2])
            into[box + 3], into[box + 4] = min(into[box + 3], row[box + 3]), max(into[box + 4], row[box + 4])
    return stats[:regions].copy()


def landmark_regions(classes: np.ndarray) -> list[dict[int, Blob]]:
    """Connected regions (8-connected) of the landmark colours (yellow, sky-blue, pink) taken together, each
    as the bounding box of every colour in it with at least MIN_BLOB_PIXELS pixels, in the raster order of
    their first pixels. A beacon's two bands touch, so a beacon is one region holding pink and a goal
    colour. (Compiled labelling: scipy's label and a mask per region cost four times as much.)"""
    regions = []
    for stats in _label(classes, YELLOW, PINK):
        if stats[0] < MIN_BLOB_PIXELS:
            continue
        region = {}
        for colour in (YELLOW, SKYBLUE, PINK):
            box = stats[1 + 5 * (colour - YELLOW) : 6 + 5 * (colour - YELLOW)]
            if box[0] >= MIN_BLOB_PIXELS:
                region[colour] = _box(box, colour)
        if region:
            regions.append(region)
    return regions


@dataclass(frozen=True)
class Observation:
    """A landmark seen in one frame: its name, bearing (rad, body frame, left positive) and distance (m),
    with standard deviations for the filter."""

    landmark: str
    bearing_rad: float
    distance_m: float
    bearing_sd_rad: float
    distance_sd_m: float
    blob: Blob


def landmark_positions() -> dict[str, tuple[float, float]]:
    """Field positions (x, y), m, of every landmark the robot knows by name: the beacons' axes and the goal
    mouths (what a goal's apparent height measures the distance to is its front crossbar)."""
    out = {b.name: (b.x, b.y) for b in field.BEACONS}
    out.update({f"goal_{goal}": xy for goal, xy in field.GOALS.items()})
    return out


_BEACON_BY_BANDS = {(b.top, b.bottom): b.name for b in field.BEACONS}


def _touches_edge(blob: Blob, shape: tuple[int, int]) -> bool:
    return blob.left == 0 or blob.top == 0 or blob.right == shape[1] - 1 or blob.bottom == shape[0] - 1


class CameraModel:
    """A robot's head camera as its vision models it: the image centre and focal length (px) of ``pixels``
    (width, height; HeadCamera's) over the camera's fovy, and the camera's pose in the body frame from the
    head joints, from the robot's own model (ProfileWorld.camera_in_body); _ray gives a pixel's ray."""

    def __init__(self, world: ProfileWorld, pixels: tuple[int, int] = HEAD_CAMERA_PX) -> None:
        self.world = world
        self.cx = pixels[0] / 2
        self.cy = pixels[1] / 2
        fovy = world.model.cam_fovy[world.model.camera(world.camera).id]
        self.focal_px = self.cy / math.tan(math.radians(fovy) / 2)

    def camera_in_body(self, head_joints_rad: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Camera position (3,), m, and rotation (3, 3) (columns: camera x right, y up, z backwards) in the
        body frame, by forward kinematics of the head joints."""
        return self.world.camera_in_body(head_joints_rad)


def observe(
    frame: np.ndarray,
    head_joints_rad: np.ndarray,
    camera: CameraModel,
    up: np.ndarray = UP,
) -> list[Observation]:
    """Every goal and beacon recognised in one RGB frame, as bearing and distance observations.

    ``up`` is the vertical in the body frame (from the accelerometer: a walking body pitches by several
    degrees, and distances are measured from elevation angles).

    A region with pink and a goal colour is a beacon, named by which colour is on top; it is kept only if
    the bands stack like a beacon's (about twice as tall as wide, the two bands of similar width), so a
    goal seen behind a beacon does not pass for one. The largest region of one goal colour alone is that
    goal. Landmarks cut by the image border are skipped: their size and centre would lie.
    """
    classes = segment(frame)
    regions = landmark_regions(classes)
    # the camera's pose in the body frame (forward kinematics), once a frame that may hold a landmark
    pose = camera.camera_in_body(head_joints_rad) if regions else None
    observations: list[Observation] = []
    goals: dict[int, Blob] = {}
    for region in regions:
        goal_colours = [c for c in (YELLOW, SKYBLUE) if c in region]
        if PINK in region and goal_colours:
            pink = region[PINK]
            other = region[max(goal_colours, key=lambda c: region[c].pixels)]
            top, bottom = (
                (pink, other) if pink.top + pink.bottom < other.top + other.bottom else (other, pink)
            )
            box = Blob(
                PINK,
                top.top,
                bottom.bottom,
                min(top.left, bottom.left),
                max(top.right, bottom.right),
                top.pixels + bottom.pixels,
            )
            widths_match = min(top.width, bottom.width) >= 0.6 * max(top.width, bottom.width)
            if not (widths_match and 1.2 <= box.height / box.width <= 3.5) or _touches_edge(
                box, classes.shape
            ):
                continue
            bands = (CLASS_NAMES[top.colour], CLASS_NAMES[bottom.colour])
            observations.append(_beacon_observation(_BEACON_BY_BANDS[bands], box, pose, camera, up))
        elif len(goal_colours) == 1 and PINK not in region:
            blob = region[goal_colours[0]]
            if blob.pixels >= 40 and (blob.colour not in goals or blob.pixels > goals[blob.colour].pixels):
                goals[blob.colour] = blob
    for colour, blob in goals.items():
        if blob.top > 0 and blob.bottom < classes.shape[0] - 1:
            name = f"goal_{CLASS_NAMES[colour]}"
            observations.append(_goal_observation(name, blob, pose, camera, up))
    return observations


def _locate(
    blob: Blob, height_m: float, beyond_m: float, pose: CameraPose, camera: CameraModel, up: np.ndarray
) -> tuple[float, float]:
    """Bearing (rad) and ground distance (m) from the body origin of a vertical landmark that fills the
    blob's rows with ``height_m``, located ``beyond_m`` behind its visible face; ``pose`` is the
    camera's position and rotation in the body frame (CameraModel.camera_in_body).

    A vertical segment of height H at horizontal distance D from the camera spans elevations with
    tan(top) - tan(bottom) = H / D, whatever way the camera looks; elevations are taken against ``up``.
    """
    pos, rotation = pose
    column, lens = (blob.left + blob.right + 1) / 2, (camera.cx, camera.cy, camera.focal_px)
    rows = (float(blob.top), float(blob.bottom + 1), (blob.top + blob.bottom + 1) / 2)
    return _locate_rays(column, rows, lens, pos, rotation, up, height_m, beyond_m)


@njit
def _ray(column: float, row: float, lens, rotation: np.ndarray) -> np.ndarray:
    """Unit direction (3,) in the body frame of pixel position (column, row) (0.5 = middle of the first
    pixel) for a camera model's ``lens`` (cx, cy, focal_px) and the rotation camera_in_body gives."""
    d = rotation @ np.array([(column - lens[0]) / lens[2], -(row - lens[1]) / lens[2], -1.0])
    return d / np.sqrt(d @ d)


@njit
def _tan_elevation(d: np.ndarray, up: np.ndarray) -> float:
    vertical = d @ up
    return vertical / math.sqrt(max(1.0 - vertical * vertical, 1e-12))


@njit
def _locate_rays(column, rows, lens, pos, rotation, up, height_m, beyond_m) -> tuple[float, float]:
    """_locate's arithmetic, compiled (numpy's calls on 3-vectors cost about 50 us a landmark): the
    blob's centre column and its top, bottom and centre rows (pixel coordinates)."""
    top, bottom, centre = (
        _ray(column, rows[0], lens, rotation),
        _ray(column, rows[1], lens, rotation),
        _ray(column, rows[2], lens, rotation),
    )
    distance = height_m / max(_tan_elevation(top, up) - _tan_elevation(bottom, up), 1e-6) + beyond_m
    level = centre - (centre @ up) * up
    point = pos + distance * level / np.sqrt(level @ level)
    return math.atan2(point[1], point[0]), math.hypot(point[0], point[1])


def _beacon_observation(
    name: str, box: Blob, pose: CameraPose, camera: CameraModel, up: np.ndarray
) -> Observation:
    # the two bands' height gives the distance to the facing surface, one radius more to the beacon's axis;
    # the width is not used: the cylinder's shaded flanks fall out of the colour table, so it reads small
    bearing, distance = _locate(box, BEACON_COLOURED_HEIGHT_M, field.BEACON_RADIUS, pose, camera, up)
    return Observation(name, bearing, distance, math.radians(2.0), 0.05 * distance, box)


def _goal_observation(
    name: str, blob: Blob, pose: CameraPose, camera: CameraModel, up: np.ndarray
) -> Observation:
    bearing, distance = _locate(blob, GOAL_HEIGHT_M, 0.0, pose, camera, up)
    return Observation(name, bearing, distance, math.radians(8.0), 3.0 * distance, blob)
