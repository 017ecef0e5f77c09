"""Videos of a trial: from a camera that follows the robot, or through the robot's own eyes (MP4 or GIF)."""

from __future__ import annotations

import math
from pathlib import Path

import imageio.v3 as iio
import numpy as np
from PIL import Image, ImageDraw

from robot_agent.perception import Sighting
from sim_field import World, field
from sim_field.camera import HEAD_CAMERA_PX, FollowCamera

VIDEO_SUFFIXES = (".mp4", ".gif")


FOLLOW_DISTANCE_M = 0.9  # the follow camera's distance from an ERS-7-sized robot


class VideoRecorder:
    """Collects follow-camera frames at ``fps`` during a trial; ``save`` writes them to an .mp4 or .gif.
    ``scale``: the robot's size over the ERS-7's; the camera stands that many times FOLLOW_DISTANCE_M away."""

    def __init__(
        self, world: World, fps: float = 30.0, width: int = 480, height: int = 360, scale: float = 1.0
    ) -> None:
        self.fps = fps
        self._camera = FollowCamera(world, width=width, height=height, distance_m=FOLLOW_DISTANCE_M * scale)
        self._next_s = 0.0
        self.frames: list[np.ndarray] = []

    def __call__(self, world: World, walk_time_s: float) -> None:
        """The trial's per-control-step hook: grab a frame whenever one is due."""
        if walk_time_s + 1e-9 >= self._next_s:
            self.frames.append(self._camera.frame())
            self._next_s += 1.0 / self.fps

    def save(self, path: str | Path) -> Path:
        """Write the frames; the suffix (.mp4 or .gif) picks the format."""
        self._camera.close()
        return write_video(path, self.frames, self.fps)


def write_video(path: str | Path, frames: list[np.ndarray], fps: float) -> Path:
    """Write RGB frames as an .mp4 (H.264 through ffmpeg) or a .gif, chosen by the suffix."""
    path = Path(path)
    if path.suffix.lower() not in VIDEO_SUFFIXES:
        raise ValueError(f"video file must end in {' or '.join(VIDEO_SUFFIXES)}, got {path.name!r}")
    if not frames:
        raise ValueError("no frames were recorded")
    path.parent.mkdir(parents=True, exist_ok=True)
    if path.suffix.lower() == ".gif":
        iio.imwrite(path, np.stack(frames), duration=1000.0 / fps, loop=0)
    else:
        iio.imwrite(path, np.stack(frames), fps=fps, macro_block_size=8)
    return path


class CameraVideo:
    """The robot's own view, for a trial run with ``keep_frames``: each head-camera frame (twice its size)
    with the recognised landmarks boxed and named, beside a top-down map of the field as tall as the view
    (with a legend below it) with the estimated path (red) and the true path (white) so far."""

    SCALE = 2
    LEGEND_PX = 32  # the band under the map that names the two paths
    MAP_PX_PER_M = (HEAD_CAMERA_PX[1] * SCALE - LEGEND_PX) / field.CARPET_Y  # the map fills the view's height
    ESTIMATED_RGB, TRUE_RGB = (255, 40, 40), (255, 255, 255)

    def __init__(self) -> None:
        self.true_path: list[tuple[float, float, float]] = []  # (time s, x m, y m)

    def __call__(self, world: World, walk_time_s: float) -> None:
        """The trial's per-control-step hook: record the ground truth for the map."""
        pose = world.true_pose()
        self.true_path.append((walk_time_s, pose.x_m, pose.y_m))

    def _map_xy(self, x: float, y: float) -> tuple[float, float]:
        w, h = self._map_size
        return w / 2 + x * self.MAP_PX_PER_M, h / 2 - y * self.MAP_PX_PER_M

    @property
    def _map_size(self) -> tuple[int, int]:
        return round(field.CARPET_X * self.MAP_PX_PER_M), round(field.CARPET_Y * self.MAP_PX_PER_M)

    def _base_map(self) -> Image.Image:
        image = Image.new("RGB", self._map_size, tuple(int(255 * c) for c in field.CARPET_RGB))
        draw = ImageDraw.Draw(image)
        for _, x0, y0, x1, y1 in field.line_segments():
            draw.line([self._map_xy(x0, y0), self._map_xy(x1, y1)], fill=(240, 240, 240), width=1)
        for goal, (gx, gy) in field.GOALS.items():
            depth = math.copysign(field.GOAL_DEPTH, gx)
            corners = [
                self._map_xy(gx, gy - field.GOAL_WIDTH / 2),
                self._map_xy(gx + depth, gy + field.GOAL_WIDTH / 2),
            ]
            xs, ys = sorted(c[0] for c in corners), sorted(c[1] for c in corners)
            draw.rectangle([xs[0], ys[0], xs[1], ys[1]], fill=_rgb(field.COLOURS[goal]))
        for b in field.BEACONS:
            cx, cy = self._map_xy(b.x, b.y)
            draw.ellipse(
                [cx - 4, cy - 4, cx + 4, cy + 4],
                fill=_rgb(field.COLOURS[b.top]),
                outline=_rgb(field.COLOURS[b.bottom]),
                width=2,
            )
        return image

    def _legend(self, width: int) -> Image.Image:
        band = Image.new("RGB", (width, self.LEGEND_PX), (0, 0, 0))
        draw = ImageDraw.Draw(band)
        x, y = 8, self.LEGEND_PX // 2
        for colour, text in ((self.ESTIMATED_RGB, "estimated path"), (self.TRUE_RGB, "true path")):
            draw.line([(x, y), (x + 24, y)], fill=colour, width=3)
            draw.text((x + 30, y - 6), text, fill=(230, 230, 230))
            x += 30 + int(draw.textlength(text)) + 24
        return band

    def frames(self, sightings: list[Sighting]) -> list[np.ndarray]:
        """One composed video frame per sighting."""
        base = self._base_map()
        legend = self._legend(base.width)
        out = []
        estimated: list[tuple[float, float]] = []
        for s in sightings:
            view = Image.fromarray(s.frame).resize(
                (s.frame.shape[1] * self.SCALE, s.frame.shape[0] * self.SCALE), Image.NEAREST
            )
            draw = ImageDraw.Draw(view)
            for o in s.observations:
                b = o.blob
                box = [
                    b.left * self.SCALE,
                    b.top * self.SCALE,
                    (b.right + 1) * self.SCALE,
                    (b.bottom + 1) * self.SCALE,
                ]
                draw.rectangle(box, outline=(255, 0, 0), width=2)
                label = o.landmark.replace("beacon_", "").replace("goal_", "goal ")
                text = f"{label} {o.distance_m:.2f} m"
                left = min(box[0], view.width - draw.textlength(text) - 2)  # whole, even at the right edge
                draw.text((max(0, left), max(0, box[1] - 12)), text, fill=(255, 255, 0))
            x, y, heading = s.estimate
            draw.text(
                (4, 4),
                f"t {s.time_s:5.2f} s  est x {x:+.2f} y {y:+.2f} m  {math.degrees(heading):+.0f} deg",
                fill=(255, 255, 255),
            )
            estimated.append(self._map_xy(x, y))
            chart = base.copy()
            pen = ImageDraw.Draw(chart)
            truth = [self._map_xy(px, py) for t, px, py in self.true_path if t <= s.time_s + 1e-9]
            if len(truth) > 1:
                pen.line(truth, fill=self.TRUE_RGB, width=2)
            if len(estimated) > 1:
                pen.line(estimated, fill=self.ESTIMATED_RGB, width=2)
            ex, ey = estimated[-1]
            pen.line(
                [(ex, ey), (ex + 14 * math.cos(heading), ey - 14 * math.sin(heading))],
                fill=self.ESTIMATED_RGB,
                width=2,
            )
            height = max(view.height, chart.height + legend.height)
            canvas = Image.new("RGB", (view.width + chart.width, height), (0, 0, 0))
            canvas.paste(view, (0, 0))
            canvas.paste(chart, (view.width, 0))
            canvas.paste(legend, (view.width, chart.height))
            out.append(np.asarray(canvas))
        return out

    def save(self, path: str | Path, sightings: list[Sighting], fps: float) -> Path:
        """Write the composed frames (.mp4 or .gif)."""
        return write_video(path, self.frames(sightings), fps)


def _rgb(colour: tuple[float, float, float]) -> tuple[int, int, int]:
    return tuple(int(255 * c) for c in colour)
