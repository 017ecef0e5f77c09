"""Offscreen rendering tuned for the CPU: the robot's head camera and a following camera for videos.

Two looks of one model. The head camera's is calibrated (the vision pipeline's colour table reads its
pixels): flat headlight, no shadows, no sky, the model's own colours and shapes. The follow camera only
makes pictures for people, so it dresses its own scene after MuJoCo builds it (``FollowCamera._dress``): the
robot drawn white and rounded (boxes as ellipsoids, a dark visor over its camera), a sun that casts a soft
shadow, and the model's gradient sky; none of it touches the model's geoms, the physics or the head
camera's frames (tests/test_follow_camera.py).

With shadows, reflections and skybox off and the model's ``<quality shadowsize="0" offsamples="0"/>``, a
208 x 160 head-camera frame costs about 1.5 ms on Mesa's CPU renderer instead of about 55 ms
(docs/facts.md, "Simulating the robot in MuJoCo").
The head camera also draws cylinders and spheres with fewer facets and boxes with one quad a face
(HEAD_CAMERA_QUALITY): half of what remained was MuJoCo's default tessellation (28 x 16), and at 208 x 160
a 16-sided beacon is round to the pixel: 1.4 -> 0.8 ms a frame (benchmarks/trial_speed.py); MuJoCo
splits each box face into 4 x 4 quads for its lighting, which a flat-lit field line does not need (about
one pixel a frame changes, at a box's edge; 15% of a frame). It leaves out the geoms wholly outside its
view (frustum culling), which changes no pixel. Rendering with a GL context and framebuffer of its own,
the frame's size, rather than through mujoco.Renderer (``_Renderer``): 0.8-1.2 -> 0.65-0.73 ms a frame at
the start (load 2.5, alternated with the code before), the same pixels. Of a frame about 0.4 ms is Mesa
rasterising (the carpet and the surround, which fill the view, are half of it), 0.1 ms MuJoCo handing it
the scene and 0.05 ms reading the pixels back.
"""

from __future__ import annotations

import functools
import math
import os

import mujoco
import numpy as np
from mujoco import gl_context

from sim_field import ers7
from sim_field.jit import njit
from sim_field.world import World

_FLAGS_OFF = (
    mujoco.mjtRndFlag.mjRND_SHADOW,
    mujoco.mjtRndFlag.mjRND_REFLECTION,
    mujoco.mjtRndFlag.mjRND_SKYBOX,
    mujoco.mjtRndFlag.mjRND_FOG,
    mujoco.mjtRndFlag.mjRND_HAZE,
)


_ALL = mujoco.mjtCatBit.mjCAT_ALL.value  # every category of scene element


class RenderError(RuntimeError):
    """Offscreen rendering is not available (no EGL/OSMesa context)."""


# the head camera's tessellation: facets of cylinders, spheres and capsules, quads of a box's face
HEAD_CAMERA_QUALITY = {"numslices": 16, "numstacks": 4, "numquads": 1}
HEAD_CAMERA_PX = (ers7.CAMERA_WIDTH, ers7.CAMERA_HEIGHT)  # every robot's head camera: the ERS-7's 208 x 160


@functools.cache
def _owned_context_class() -> type:
    """MUJOCO_GL's GL context class without its ``__del__``, which frees the context at garbage collection
    (in any order with the render context that needs it) and raises for a context that failed to be made;
    a renderer frees its own in ``close`` (mujoco.Renderer does the same)."""
    backend = gl_context.GLContext
    if backend is None:
        raise RuntimeError(f"no OpenGL backend for MUJOCO_GL={os.environ.get('MUJOCO_GL')!r}")
    return type(f"_Owned{backend.__name__}", (backend,), {"__del__": lambda self: None})


class _Renderer:
    """An offscreen OpenGL context of its own (MUJOCO_GL's: EGL, OSMesa) with MuJoCo's render context and
    framebuffer sized to its frames, drawing a world's scene with the CPU-friendly flags. ``quality``, if
    given, overrides the model's ``visual/quality`` settings its context is made with (HEAD_CAMERA_QUALITY's
    tessellation, the follow camera's shadow map; the model's own are kept for others).

    It calls MuJoCo's scene and render functions itself rather than through mujoco.Renderer, which looks
    the camera up by name, copies the scene's flags and flips a fresh copy of the pixels every frame; and
    its framebuffer is the frame's size, not the model's ``offwidth`` x ``offheight`` (640 x 480 by
    default), all of which is cleared every frame. The pixels are the same."""

    flags_on: tuple[mujoco.mjtRndFlag, ...] = ()  # of _FLAGS_OFF, those this renderer keeps on
    MAX_GEOMS = 10_000  # the scene's room, as mujoco.Renderer's: the field and the ERS-7 are 50 geoms

    def __init__(self, world: World, width: int, height: int, quality: dict[str, int] | None = None) -> None:
        self.world = world
        model = world.model
        overrides = [(model.vis.quality, name, value) for name, value in (quality or {}).items()]
        overrides += [(model.vis.global_, "offwidth", width), (model.vis.global_, "offheight", height)]
        kept = [(settings, name, getattr(settings, name)) for settings, name, _ in overrides]
        self._context = self._mjr = None
        try:
            for settings, name, value in overrides:
                setattr(settings, name, value)  # read when the render context is made
            self._context = _owned_context_class()(width, height)
            self._context.make_current()
            self._mjr = mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_150.value)
            mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN.value, self._mjr)
        except Exception as exc:  # mujoco raises bare Exception/RuntimeError types from the GL layer
            self.close()
            raise RenderError(
                f"offscreen rendering failed ({exc}); set MUJOCO_GL=egl (or osmesa) and install Mesa"
            ) from exc
        finally:
            for settings, name, value in kept:
                setattr(settings, name, value)
        self.scene = mujoco.MjvScene(model, maxgeom=self.MAX_GEOMS)
        self._option = mujoco.MjvOption()
        self._rect = mujoco.MjrRect(0, 0, width, height)
        self._pixels = np.empty((height, width, 3), np.uint8)  # bottom row first, as OpenGL reads them

    def _draw(self, camera: mujoco.MjvCamera, hidden: np.ndarray | None = None) -> np.ndarray:
        """The view from a camera, ``hidden`` geoms (model ids) left out of the scene: the renderer's own
        pixel buffer, (height, width, 3) uint8 RGB, bottom row first, overwritten by the next draw."""
        world, scene = self.world, self.scene
        rgba = world.model.geom_rgba
        if hidden is not None and hidden.size:
            alpha = rgba[hidden, 3].copy()
            rgba[hidden, 3] = 0.0  # mjv_updateScene skips a geom that is fully transparent
        try:
            mujoco.mjv_updateScene(world.model, world.data, self._option, None, camera, _ALL, scene)
        finally:
            if hidden is not None and hidden.size:
                rgba[hidden, 3] = alpha
        for flag in _FLAGS_OFF:
            scene.flags[flag] = flag in self.flags_on
        self._dress(scene)
        if self._mjr is None:
            raise RenderError("the renderer is closed")
        self._context.make_current()
        mujoco.mjr_render(self._rect, scene, self._mjr)
        mujoco.mjr_readPixels(self._pixels, None, self._rect, self._mjr)
        return self._pixels

    def _dress(self, scene: mujoco.MjvScene) -> None:
        """Change the scene MuJoCo built before it is drawn; nothing by default."""

    def close(self) -> None:
        """Free the render context and the OpenGL context (the render context's resources need it
        current)."""
        if self._mjr is not None:
            self._context.make_current()
            self._mjr.free()
            self._mjr = None
        if self._context is not None:
            self._context.free()
            self._context = None

    def __del__(self) -> None:
        # not contextlib.suppress: at interpreter exit module globals (the GL bindings too) may be gone
        try:  # noqa: SIM105
            self.close()
        except Exception:
            pass

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class _Frustum:
    """Which geoms lie wholly outside a camera's view (frustum culling): their bounding spheres are beyond
    one of its four sides, in front of its near plane or past its far one. Such geoms colour no pixel, so
    leaving them out of the scene changes no frame; it saves their drawing, which costs Mesa's CPU
    renderer about as much whether or not they are in view (the robot's own 15 geoms, never in its
    camera's view, were a quarter of a frame). Planes (no bounding sphere) are always drawn."""

    MARGIN = 1.01  # spheres are grown by 1% and MARGIN_M: culling never cuts a geom that shows
    MARGIN_M = 0.001

    def __init__(self, model: mujoco.MjModel, camera_id: int, aspect: float) -> None:
        self.geoms = np.flatnonzero(model.geom_rbound > 0)
        self.radius = model.geom_rbound[self.geoms] * self.MARGIN + self.MARGIN_M
        tan_y = math.tan(math.radians(model.cam_fovy[camera_id]) / 2)
        tan_x = tan_y * aspect
        # the four side planes through the camera, as (x, y, depth) inward normals in the camera's frame
        self.sides = (
            np.array([[1.0, 0.0, tan_x], [-1.0, 0.0, tan_x], [0.0, 1.0, tan_y], [0.0, -1.0, tan_y]])
            / np.sqrt(1.0 + np.array([tan_x, tan_x, tan_y, tan_y]) ** 2)[:, None]
        )
        extent = model.stat.extent
        self.near_m, self.far_m = model.vis.map.znear * extent, model.vis.map.zfar * extent

    def outside(self, geom_xpos: np.ndarray, camera_pos: np.ndarray, camera_xmat: np.ndarray) -> np.ndarray:
        """Model ids of the geoms wholly outside the view of a camera at camera_pos (3,), m, with axes
        camera_xmat (9,) (MuJoCo's: x right, y up, looking along -z)."""
        return _outside(
            self.geoms, self.radius, self.sides, self.near_m, self.far_m, geom_xpos, camera_pos, camera_xmat
        )


@njit
def _outside(geoms, radius, sides, near_m, far_m, geom_xpos, camera_pos, camera_xmat) -> np.ndarray:
    """_Frustum.outside, compiled: it runs every frame, and numpy's dozen calls on 50 geoms cost 25 us
    against 5 (benchmarks at the time of writing)."""
    out = np.zeros(geoms.size, np.bool_)
    for n in range(geoms.size):
        offset = geom_xpos[geoms[n]] - camera_pos
        x = offset[0] * camera_xmat[0] + offset[1] * camera_xmat[3] + offset[2] * camera_xmat[6]
        y = offset[0] * camera_xmat[1] + offset[1] * camera_xmat[4] + offset[2] * camera_xmat[7]
        depth = -(offset[0] * camera_xmat[2] + offset[1] * camera_xmat[5] + offset[2] * camera_xmat[8])
        r = radius[n]
        outside = depth < near_m - r or depth > far_m + r
        for side in range(4):
            outside = outside or x * sides[side, 0] + y * sides[side, 1] + depth * sides[side, 2] < -r
        out[n] = outside
    return geoms[out]


class HeadCamera(_Renderer):
    """The robot's own camera (its profile's ``camera``): 208 x 160 pixels, the ERS-7's resolution.

    Like a real CMOS camera its frames are noisy: every pixel gets sensor noise (standard deviation
    ``noise_sd`` in 0-255 units) and every frame a small exposure change (``gain_sd``, relative). Drawing
    100 000 normal numbers a frame would cost more than rendering it, so the pixel noise is drawn once (from
    ``noise_seed``) into a bank of noise frames, and each frame takes one of them and its exposure from the
    world's seeded generator: frames depend on the world's seed alone, however long the camera lives. The
    head's own motion while walking is in the image anyway: the camera is rendered from the swaying head.
    """

    NOISE_BANK = 8

    def __init__(
        self, world: World, noise_sd: float = 5.0, gain_sd: float = 0.03, noise_seed: int = 0
    ) -> None:
        if world.camera is None:
            raise RenderError(f"robot {world.name!r} has no head camera")
        self.width_px, self.height_px = HEAD_CAMERA_PX
        super().__init__(world, self.width_px, self.height_px, HEAD_CAMERA_QUALITY)
        shape = (self.NOISE_BANK, self.height_px, self.width_px, 3)
        bank = np.random.default_rng(noise_seed).normal(0.0, noise_sd, shape) if noise_sd > 0 else None
        # int8, within +-127 grey levels: a bank of 8 frames is 0.8 MB (int16's 1.6), read from every frame
        self._noise = None if bank is None else np.clip(np.round(bank), -127, 127).astype(np.int8)
        self._gain_sd = gain_sd
        model = world.model
        self._camera_id = model.camera(world.camera).id
        self._camera = mujoco.MjvCamera()
        self._camera.type, self._camera.fixedcamid = mujoco.mjtCamera.mjCAMERA_FIXED, self._camera_id
        self._culled = _Frustum(model, self._camera_id, self.width_px / self.height_px)

    def frame(self) -> np.ndarray:
        """The current view, (160, 208, 3) uint8 RGB, with sensor noise."""
        data = self.world.data
        hidden = self._culled.outside(
            data.geom_xpos, data.cam_xpos[self._camera_id], data.cam_xmat[self._camera_id]
        )
        upside_down = self._draw(self._camera, hidden)
        if self._noise is None and self._gain_sd == 0:
            return np.flipud(upside_down).copy()
        rng = self.world.rng
        noisy = np.flipud(upside_down).astype(np.int16)  # top row first, in one pass with the conversion
        if self._gain_sd > 0:  # exposure in integer arithmetic (gain in 1/64 steps): float costs 5x more
            noisy *= np.int16(round(64 * (1.0 + rng.normal(0.0, self._gain_sd))))
            noisy >>= 6
        if self._noise is not None:
            noisy += self._noise[rng.integers(self.NOISE_BANK)]
        return np.clip(noisy, 0, 255, out=noisy).astype(np.uint8)


class FollowCamera(_Renderer):
    """A camera that follows the robot's torso from behind and above, for videos and pictures: the robot
    white and rounded under a sun with a soft shadow, against a sky (the module docstring)."""

    flags_on = (mujoco.mjtRndFlag.mjRND_SHADOW, mujoco.mjtRndFlag.mjRND_SKYBOX)
    SHELL_RGBA = (0.93, 0.93, 0.91, 1.0)  # the ERS-7's white plastic
    DARK_RGBA = (0.13, 0.13, 0.14, 1.0)  # rubber paws and dark parts stay dark
    VISOR_RGBA = (0.05, 0.05, 0.07, 1.0)  # the smoked face plate over the camera
    SUN_DIR = (-0.45, 0.5, -0.74)  # from above and to one side, so the shadow falls beside the robot
    BOX_ROUNDING = 1.15  # a box is drawn as the ellipsoid of its half sizes times this: rounded, as big

    def __init__(
        self,
        world: World,
        width: int = 480,
        height: int = 360,
        distance_m: float = 0.9,
        azimuth_deg: float = 140.0,
        elevation_deg: float = -22.0,
    ) -> None:
        super().__init__(world, width, height, {"shadowsize": 2048, "offsamples": 0})
        self.camera = mujoco.MjvCamera()
        self.camera.type = mujoco.mjtCamera.mjCAMERA_TRACKING
        self.camera.trackbodyid = world.root_body
        self.camera.distance = distance_m
        self.camera.azimuth = azimuth_deg
        self.camera.elevation = elevation_deg
        model = world.model
        root = model.body_rootid[world.root_body]
        self._robot_geoms = {g for g in range(model.ngeom) if model.body_rootid[model.geom_bodyid[g]] == root}

    def frame(self) -> np.ndarray:
        """The current view, (height, width, 3) uint8 RGB."""
        return np.flipud(self._draw(self.camera)).copy()

    def _dress(self, scene: mujoco.MjvScene) -> None:
        for i in range(scene.ngeom):
            geom = scene.geoms[i]
            if geom.objtype != mujoco.mjtObj.mjOBJ_GEOM or geom.objid not in self._robot_geoms:
                continue
            dark = float(np.mean(geom.rgba[:3])) < 0.2
            geom.rgba[:] = self.DARK_RGBA if dark else self.SHELL_RGBA
            geom.specular, geom.shininess = (0.2, 0.3) if dark else (0.55, 0.7)
            geom.castshadow = 1
            if geom.type == mujoco.mjtGeom.mjGEOM_BOX:
                geom.type = mujoco.mjtGeom.mjGEOM_ELLIPSOID
                geom.size[:] = np.asarray(geom.size) * self.BOX_ROUNDING
        if self.world.camera is not None and scene.ngeom < scene.maxgeom:
            data, camera = self.world.data, self.world.model.camera(self.world.camera).id
            mujoco.mjv_initGeom(
                scene.geoms[scene.ngeom],
                mujoco.mjtGeom.mjGEOM_ELLIPSOID,
                np.array([0.028, 0.02, 0.006]),  # across, up, depth of the face plate, m
                data.cam_xpos[camera],
                data.cam_xmat[camera],
                np.array(self.VISOR_RGBA, dtype=np.float32),
            )
            scene.geoms[scene.ngeom].specular = 0.9
            scene.geoms[scene.ngeom].shininess = 0.9
            scene.ngeom += 1
        headlight = scene.lights[0]
        headlight.ambient[:] = (0.42, 0.42, 0.44)
        headlight.diffuse[:] = (0.25, 0.25, 0.25)
        headlight.specular[:] = (0.1, 0.1, 0.1)
        if scene.nlight < len(scene.lights):
            sun = scene.lights[scene.nlight]
            sun.type = mujoco.mjtLightType.mjLIGHT_DIRECTIONAL
            sun.headlight = 0
            sun.dir[:] = self.SUN_DIR
            sun.pos[:] = np.asarray(self.world.data.xpos[self.world.root_body]) - 3.0 * np.asarray(
                self.SUN_DIR
            )
            sun.ambient[:] = (0.0, 0.0, 0.0)
            sun.diffuse[:] = (0.55, 0.54, 0.5)
            sun.specular[:] = (0.35, 0.35, 0.33)
            sun.castshadow = 1
            sun.bulbradius = 0.08  # a wide sun: soft shadow edges
            sun.softness = 1.0
            scene.nlight += 1
