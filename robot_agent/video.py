"""Recording a trial as a video from a camera that follows the robot (MP4 through ffmpeg, or GIF)."""

from __future__ import annotations

from pathlib import Path

import imageio.v3 as iio
import numpy as np

from sim_field import World
from sim_field.camera import FollowCamera

VIDEO_SUFFIXES = (".mp4", ".gif")


class VideoRecorder:
    """Collects follow-camera frames at ``fps`` during a trial; ``save`` writes them to an .mp4 or .gif."""

    def __init__(self, world: World, fps: float = 30.0, width: int = 480, height: int = 360) -> None:
        self.fps = fps
        self._camera = FollowCamera(world, width=width, height=height)
        self._next_s = 0.0
        self.frames: list[np.ndarray] = []

    def __call__(self, world: World, walk_time_s: float) -> None:
        """The trial's per-control-step hook: grab a frame whenever one is due."""
        if walk_time_s + 1e-9 >= self._next_s:
            self.frames.append(self._camera.frame())
            self._next_s += 1.0 / self.fps

    def save(self, path: str | Path) -> Path:
        """Write the frames; the suffix (.mp4 or .gif) picks the format."""
        path = Path(path)
        if path.suffix.lower() not in VIDEO_SUFFIXES:
            raise ValueError(f"video file must end in {' or '.join(VIDEO_SUFFIXES)}, got {path.name!r}")
        self._camera.close()
        if not self.frames:
            raise ValueError("no frames were recorded")
        path.parent.mkdir(parents=True, exist_ok=True)
        if path.suffix.lower() == ".gif":
            iio.imwrite(path, np.stack(self.frames), duration=1000.0 / self.fps, loop=0)
        else:
            iio.imwrite(path, np.stack(self.frames), fps=self.fps, macro_block_size=8)
        return path
