"""The stage every protocol shares: a SAPIEN scene with a wooden table, a floor and lighting, stepped at a
fixed physics time step on one thread, and the simulated clock the recordings are stamped with.

Frames: ``world`` has its origin on the floor under the workspace centre, z up; the ``table`` frame sits at
the workspace centre on the table surface, x along the push direction (see docs/INTERNAL-API.md).
"""

from __future__ import annotations

import argparse
import json
import os
from collections.abc import Callable
from dataclasses import asdict, dataclass
from functools import cache
from pathlib import Path

import numpy as np
import sapien

from afford_data import messages
from afford_data.errors import AffordError, InputError
from afford_data.messages import NANOSECONDS
from recorder import objects

EPOCH_NS = 1_700_000_000 * NANOSECONDS
"""Log time of simulated time zero: a fixed epoch, so no stamp is ever 0 and reruns give equal stamps."""

INSTALL_HINT = ("install Mesa's lavapipe Vulkan driver (Debian 13: `apt-get install mesa-vulkan-drivers`; "
                "Debian 12: mesa-vulkan-drivers from bookworm-backports), or run `make setup`")


class RenderUnavailable(AffordError):
    """SAPIEN found no Vulkan device to render with."""


@dataclass(frozen=True)
class RenderPreset:
    """How a stage renders, named by what it trades: the SAPIEN shader of the cameras that give colour and
    masks (``colour_shader``), of those that also measure depth (``depth_shader``), and whether the sun
    casts shadows. ``minimal`` shades in one forward pass and reads position and segmentation back as one
    picture (positions in whole millimetres); ``default`` is SAPIEN's deferred pipeline (float positions).
    """

    name: str
    colour_shader: str
    depth_shader: str
    shadows: bool

    def metadata(self) -> dict[str, str]:
        """The preset as the trial's ``render`` metadata record (MCAP metadata values are strings)."""
        return {key: json.dumps(value) if isinstance(value, bool) else str(value)
                for key, value in asdict(self).items()}


RENDER_PRESETS: dict[str, RenderPreset] = {
    # The protocols' perception: shadows on (the tracker sees the object's shadow on the table), float depth
    # for the range camera; colour cameras on the minimal shader, whose colour and masks match the default
    # shader's (bench/bench_record.py measures the converter's accuracy for each preset).
    "paper": RenderPreset("paper", colour_shader="minimal", depth_shader="default", shadows=True),
    # Half the work a frame: no shadow pass, every camera on the minimal shader (depth in whole millimetres).
    "fast": RenderPreset("fast", colour_shader="minimal", depth_shader="minimal", shadows=False),
}
DEFAULT_RENDER = "paper"


def render_preset(name: str) -> RenderPreset:
    """The preset called ``name``, or InputError listing the presets."""
    try:
        return RENDER_PRESETS[name]
    except KeyError:
        raise InputError(f"--render must be one of {', '.join(RENDER_PRESETS)}, got {name!r}") from None


def add_render_arguments(group: argparse._ArgumentGroup) -> None:
    """The ``--render`` and ``--image-codec`` options every protocol's recorder takes."""
    group.add_argument("--render", choices=tuple(RENDER_PRESETS),
                       help=f"render preset (default {DEFAULT_RENDER}: shadows, float depth; fast: no shadows, "
                            "minimal shader, depth in whole mm)")
    group.add_argument("--image-codec", choices=messages.IMAGE_CODECS,
                       help="how the colour video is stored: raw sensor_msgs/Image (default), or "
                            "sensor_msgs/CompressedImage as lossless png or jpeg (quality 90); depth and masks "
                            "stay raw")


def check_image_codec(codec: str) -> None:
    """InputError unless ``codec`` is one of :data:`afford_data.messages.IMAGE_CODECS`."""
    if codec not in messages.IMAGE_CODECS:
        raise InputError(f"--image-codec must be one of {', '.join(messages.IMAGE_CODECS)}, got {codec!r}")


def shader_dir(name: str) -> str:
    """The directory of SAPIEN's camera shader ``name`` (``default``, ``minimal``, ...)."""
    return str(Path(sapien.__file__).parent / "vulkan_shader" / name)


@dataclass(frozen=True)
class StageSpec:
    """Table, floor and light layout; lengths in metres, positions in the table frame."""

    timestep: float = 1.0 / 240.0
    table_height: float = 0.74
    table_size: tuple[float, float, float] = (1.40, 1.00, 0.04)
    table_centre: tuple[float, float] = (0.15, 0.0)
    table_friction: tuple[float, float] = (0.40, 0.35)
    ambient: tuple[float, float, float] = (0.32, 0.32, 0.32)
    sun_direction: tuple[float, float, float] = (-0.35, 0.3, -1.0)
    sun_colour: tuple[float, float, float] = (1.1, 1.05, 1.0)
    shadows: bool = True
    table: bool = True
    """Whether the stage has the table (a floor-only stage for mobile robots has none)."""


def _render_system() -> sapien.render.RenderSystem:
    try:
        _keep_device()
        return sapien.render.RenderSystem()
    except RuntimeError as error:
        raise RenderUnavailable(f"SAPIEN cannot render ({error}): {INSTALL_HINT}") from None


@cache
def _keep_device() -> sapien.render.RenderSystem:
    """A render system held for the process's life, in no scene: when the last one is freed (a garbage
    collection of finished trials' stages) SAPIEN frees the device and its compiled pipelines, and the next
    stage's first picture compiles them again (tens of seconds on lavapipe)."""
    return sapien.render.RenderSystem()


def worker_threads(workers: int) -> int | None:
    """Threads each of ``workers`` recording processes gives lavapipe's rasteriser and the native thread pools,
    so that together they use the cores this process may run on once (None for one worker: all of them)."""
    if workers <= 1:
        return None
    return max(1, len(os.sched_getaffinity(0)) // workers)


def check_renderer() -> None:
    """Raise RenderUnavailable with install instructions when SAPIEN finds no Vulkan device."""
    _render_system()


@cache
def wood_texture(width: int = 1400, height: int = 1000) -> np.ndarray:
    """A laminate texture (1 mm per pixel on the default table): planks along x with wavy grain, each plank
    its own shade, dark seams between them; RGBA uint8, the same pixels every time."""
    rng = np.random.default_rng(2009)
    v, u = np.mgrid[0:height, 0:width].astype(np.float64)
    planks = 7  # odd, so the centre line (the push line) runs along the middle of a plank
    position = v * planks / height
    plank = np.minimum(position.astype(int), planks - 1)
    phase = rng.uniform(0, 2 * np.pi, planks)[plank]
    tint = rng.uniform(-0.05, 0.05, planks)[plank]
    wave = 6.0 * np.sin(u / width * 2 * np.pi * 2.0 + phase) + 2.0 * np.sin(u / 90.0 + 2 * phase)
    grain = np.sin((v + wave) * 2 * np.pi / 11.0 + phase) + 0.4 * np.sin((v + 0.7 * wave) * 2 * np.pi / 29.0)
    streaks = rng.normal(0.0, 0.04, (height, 1))  # fine lines along the grain
    light, dark = np.array([0.72, 0.54, 0.35]), np.array([0.55, 0.39, 0.23])
    mix = np.clip(0.5 + 0.22 * grain + streaks, 0, 1)[..., None]
    rgb = light + (dark - light) * mix + tint[..., None]
    seams = np.abs(position - np.round(position)) * height / planks < 1.0
    rgb[seams] *= 0.55
    rgba = np.concatenate([np.clip(rgb, 0, 1) * 255, np.full((height, width, 1), 255.0)], axis=-1)
    return rgba.round().astype(np.uint8)


def placement(position: tuple[float, float, float], yaw: float, rng: np.random.Generator, *,
              position_sigma: float, yaw_sigma_deg: float) -> sapien.Pose:
    """A pose near ``position`` turned ``yaw`` (radians) about z, with Gaussian noise in x, y and yaw drawn
    from ``rng`` (x and y first, then yaw)."""
    dx, dy = rng.normal(0.0, position_sigma, 2)
    turn = yaw + np.deg2rad(rng.normal(0.0, yaw_sigma_deg))
    quaternion = [np.cos(turn / 2), 0.0, 0.0, np.sin(turn / 2)]
    return sapien.Pose([position[0] + dx, position[1] + dy, position[2]], quaternion)


class Stage:
    """A scene with table, floor and lights; :meth:`step` advances physics and the simulated clock.

    ``render=False`` builds physics only (no Vulkan needed); bodies must then be built without visuals.
    ``preset`` chooses the cameras' shaders and the shadows (:data:`RENDER_PRESETS`; the spec's ``shadows``
    and the preset's must both be on for the sun to cast them).
    Callables in :attr:`before_step` run before every physics step (e.g. rolling resistance, arm drives).
    """

    def __init__(self, spec: StageSpec = StageSpec(), *, render: bool = True,
                 preset: RenderPreset = RENDER_PRESETS[DEFAULT_RENDER]) -> None:
        # One CPU thread and enhanced determinism: the same inputs give the same trajectory, bit for bit.
        sapien.physx.set_scene_config(cpu_workers=0, enable_enhanced_determinism=True)
        systems: list[sapien.System] = [sapien.physx.PhysxCpuSystem()]
        if render:
            systems.append(_render_system())
        self.spec = spec
        self.render = render
        self.preset = preset
        self.scene = sapien.Scene(systems)
        self.scene.set_timestep(spec.timestep)
        self.steps = 0
        self.before_step: list[Callable[[], None]] = []
        self.table_pose = sapien.Pose([0.0, 0.0, spec.table_height])
        self.table = self._build_table() if spec.table else None
        self.floor = self._build_floor()
        if render:
            self._light()

    @property
    def time_s(self) -> float:
        """Simulated seconds since the stage was built."""
        return self.steps * self.spec.timestep

    @property
    def time_ns(self) -> int:
        """Log time of the current simulated instant: :data:`EPOCH_NS` plus simulated nanoseconds."""
        return EPOCH_NS + round(self.steps * self.spec.timestep * NANOSECONDS)

    def steps_for(self, seconds: float) -> int:
        """Physics steps covering ``seconds`` (at least one)."""
        return max(1, round(seconds / self.spec.timestep))

    def step(self) -> None:
        """Run the before-step hooks, advance physics one time step."""
        for hook in self.before_step:
            hook()
        self.scene.step()
        self.steps += 1

    def to_world(self, position_table: tuple[float, float, float] | np.ndarray) -> np.ndarray:
        """A table-frame position in world coordinates."""
        return self.table_pose.p + np.asarray(position_table, dtype=np.float64)

    def to_table(self, position_world: np.ndarray) -> np.ndarray:
        """A world position in table-frame coordinates."""
        return np.asarray(position_world, dtype=np.float64) - self.table_pose.p

    def add_object(self, spec: objects.ObjectSpec, pose_table: sapien.Pose) -> sapien.Entity:
        """Build ``spec`` at ``pose_table`` (table frame), with rolling resistance when it has any."""
        entity = objects.build(self.scene, spec, render=self.render)
        entity.set_pose(sapien.Pose(self.to_world(pose_table.p), pose_table.q))
        if spec.rolling_resistance > 0.0:
            self.before_step.append(objects.RollingResistance(entity, spec, self.spec.timestep).apply)
        return entity

    def _build_table(self) -> sapien.Entity:
        spec = self.spec
        sx, sy, sz = spec.table_size
        half = [sx / 2, sy / 2, sz / 2]
        centre = sapien.Pose([spec.table_centre[0], spec.table_centre[1], -sz / 2])
        builder = self.scene.create_actor_builder()
        material = sapien.physx.PhysxMaterial(spec.table_friction[0], spec.table_friction[1], 0.1)
        builder.add_box_collision(centre, half_size=half, material=material)
        if self.render:
            look = sapien.render.RenderMaterial(base_color=[1.0, 1.0, 1.0, 1.0], roughness=0.5, specular=0.3)
            look.base_color_texture = sapien.render.RenderTexture2D(wood_texture(), "R8G8B8A8Unorm", mipmap_levels=8,
                                                                    srgb=True)
            builder.add_box_visual(centre, half_size=half, material=look)
            for x in (-1, 1):
                for y in (-1, 1):
                    leg = sapien.Pose([spec.table_centre[0] + x * (sx / 2 - 0.05),
                                       spec.table_centre[1] + y * (sy / 2 - 0.05), -spec.table_height / 2])
                    builder.add_box_visual(leg, half_size=[0.025, 0.025, spec.table_height / 2 - sz / 2],
                                           material=[0.30, 0.22, 0.14])
        builder.set_initial_pose(self.table_pose)
        return builder.build_static(name="table")

    def _build_floor(self) -> sapien.Entity:
        builder = self.scene.create_actor_builder()
        down = [0.7071067811865476, 0.0, -0.7071067811865476, 0.0]  # plane normal x → world z
        builder.add_plane_collision(sapien.Pose(q=down))
        if self.render:
            builder.add_plane_visual(sapien.Pose(q=down), [1.0, 6.0, 6.0], material=[0.42, 0.42, 0.45])
        return builder.build_static(name="floor")

    def _light(self) -> None:
        spec = self.spec
        self.scene.set_ambient_light(list(spec.ambient))
        self.scene.add_directional_light(list(spec.sun_direction), list(spec.sun_colour),
                                         shadow=spec.shadows and self.preset.shadows,
                                         position=list(np.add(self.table_pose.p, [0, 0, 1.5])), shadow_scale=1.5,
                                         shadow_map_size=1024)
        self.scene.add_point_light(list(np.add(self.table_pose.p, [0.2, 0.6, 1.2])), [0.6, 0.6, 0.6])
