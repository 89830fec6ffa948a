"""The rigs' trial-to-trial variability: one declared, seeded model shared by every protocol.

A protocol's variability is data, ``assets/variability/<protocol>.yaml``: named values, each with a nominal
value, a distribution and its ``source`` (a datasheet, the paper's text, a published measurement, or
"assumed"), and the specs of its sensors. :func:`load_model` reads it at a level: ``none`` draws every value
at its nominal (the clean rig: every offset 0, every scale 1, no image noise) and ``paper`` draws them from
their distributions. A protocol applies a draw on top of its own rig, so a ``none`` trial records exactly the
bytes it recorded before the model existed.

Values are drawn once per trial (``per: trial``) or once per lighting session (``per: session``, a block of
``session_trials`` consecutive trials: a sitting of the experiment under one light). :meth:`VariabilityModel.draw`
returns a flat, JSON-able dict (:data:`TrialDraw`) that the protocol writes into its ``/afford/trial``
parameters, so a table can be stratified by what each trial drew.

``paper:GROUP,...`` (e.g. ``paper:placement,light``) varies only the named groups (a value's group is its
name up to the first dot; a sensor is its own group) and holds the rest at nominal: one source at a time, for
studying what each does (``docs/variability-study.md``). The chosen values are drawn exactly as at ``paper``
(every value is drawn, the others then reset), so they equal those of a ``paper`` session of the same seed.

The sensing helpers are pure numpy and consume only the generator passed in: :func:`noisy_colour` (shot and
read noise, exposure and white balance), :func:`structured_light_depth` (Kinect-v1-like),
:func:`stereo_depth` (disparity matching and quantisation) and :func:`tracker_noise` (a pose tracker at its
stated accuracy). Each draws from its own generator (:func:`stream`), so images never shift the physics.
"""

from __future__ import annotations

import argparse
import zlib
from dataclasses import dataclass, fields, replace
from functools import cache, lru_cache
from importlib import resources
from typing import Any, Literal

import numpy as np
import yaml
from scipy.special import ndtri

from afford_data.errors import InputError
from recorder.objects import ObjectSpec
from recorder.sensors import depth_edges

LEVELS = ("none", "paper")
DEFAULT_LEVEL = "paper"
Distribution = Literal["normal", "lognormal", "uniform"]
TrialDraw = dict[str, float]
"""What one trial drew: value name → number (JSON-serialisable)."""


# --- the model -----------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Value:
    """One varied quantity: ``nominal`` and a distribution around it.

    ``normal``: nominal + N(0, sigma); ``lognormal``: nominal · exp(N(0, sigma)) (a scale that stays positive);
    ``uniform``: U(low, high). Drawn values are clipped to [``low``, ``high``] where those are given.
    """

    name: str
    nominal: float
    distribution: Distribution
    source: str
    unit: str = ""
    sigma: float = 0.0
    low: float = -np.inf
    high: float = np.inf
    per: Literal["trial", "action", "session"] = "trial"

    @property
    def group(self) -> str:
        """What ``paper:GROUP,...`` calls it: the name up to its first dot (``placement`` of ``placement.dx_m``)."""
        return self.name.split(".", 1)[0]

    def draw(self, rng: np.random.Generator) -> float:
        """One draw from ``rng`` (always exactly one number consumed)."""
        if self.distribution == "normal":
            value = self.nominal + self.sigma * rng.standard_normal()
        elif self.distribution == "lognormal":
            value = self.nominal * np.exp(self.sigma * rng.standard_normal())
        else:
            value = rng.uniform(self.low, self.high)
        return float(np.clip(value, self.low, self.high))


@dataclass(frozen=True)
class ColourSpec:
    """A camera's image noise (EMVA 1288 terms): ``full_well_e`` electrons at a saturated pixel, ``read_noise_e``
    electrons RMS, the encoding ``gamma`` between pixel value and light, and this trial's ``exposure`` gain and
    white-balance gains (red, green, blue)."""

    full_well_e: float
    read_noise_e: float
    source: str
    gamma: float = 2.2
    exposure: float = 1.0
    white_balance: tuple[float, float, float] = (1.0, 1.0, 1.0)

    def for_trial(self, draw: TrialDraw, camera: str) -> ColourSpec:
        """This spec with the exposure and white balance ``draw`` holds for ``camera`` (``<camera>.exposure_gain``,
        ``<camera>.wb_red_gain``, ``<camera>.wb_blue_gain``; absent ones stay 1)."""
        return replace(self, exposure=draw.get(f"{camera}.exposure_gain", 1.0),
                       white_balance=(draw.get(f"{camera}.wb_red_gain", 1.0), 1.0,
                                      draw.get(f"{camera}.wb_blue_gain", 1.0)))


@dataclass(frozen=True)
class StereoSpec:
    """A correlation stereo camera: ``baseline_m``, ``focal_px`` (set from the camera model), matching noise
    ``matching_sigma_px`` and disparity steps of ``subpixel_px``; holes along depth edges (a jump over
    ``edge_jump_m`` within ``edge_width`` pixels, dropped with ``edge_hole_probability``) and beyond
    ``max_range_m``."""

    baseline_m: float
    matching_sigma_px: float
    subpixel_px: float
    source: str
    focal_px: float = 500.0
    edge_jump_m: float = 0.01
    edge_width: int = 1
    edge_hole_probability: float = 0.0
    max_range_m: float = float("inf")


@dataclass(frozen=True)
class StructuredLightSpec:
    """A structured-light range camera (Kinect v1): axial sigma ``axial_k · z²`` in total, disparity steps of
    ``subpixel_px`` for ``focal_px`` and ``baseline_m``, depth on a grid of ``lateral_step_px`` pixels, holes at
    depth edges and, with an intensity image, on surfaces darker than ``dark_level`` (dropped with
    ``dark_hole_probability``), none nearer than ``min_range_m`` or beyond ``max_range_m``."""

    axial_k: float
    source: str
    focal_px: float = 580.0
    baseline_m: float = 0.075
    subpixel_px: float = 0.125
    lateral_step_px: int = 1
    edge_jump_m: float = 0.02
    edge_width: int = 1
    edge_hole_probability: float = 0.5
    dark_level: int = 0
    dark_hole_probability: float = 0.0
    min_range_m: float = 0.5
    max_range_m: float = 5.0


@dataclass(frozen=True)
class TrackerSpec:
    """A pose tracker's static accuracy: position sigma ``position_m`` and orientation sigma
    ``orientation_deg``, each RMS per axis."""

    position_m: float
    orientation_deg: float
    source: str


KINECT_V1 = StructuredLightSpec(
    axial_k=0.0016, focal_px=580.0, baseline_m=0.075, subpixel_px=0.125, min_range_m=0.5, max_range_m=5.0,
    source="Khoshelham & Elberink 2012, Accuracy and resolution of Kinect depth data, Sensors 12:1437-1454: "
           "random depth error growing with the square of range to about 4 cm at 5 m (1.6 mm at 1 m); "
           "disparity in 1/8 pixel steps, focal length 580 px, baseline 7.5 cm")
"""The Kinect v1's range camera at its published accuracy (rigs may set the edge and dark-surface holes)."""

POLHEMUS_PATRIOT = TrackerSpec(position_m=0.0015, orientation_deg=0.4,
                                source="Polhemus Patriot datasheet: static accuracy 0.06 in (1.5 mm) RMS "
                                       "position, 0.40 deg RMS orientation")
"""A magnetic tracker at its stated accuracy (for rigs that track objects with one)."""

SENSOR_KINDS: dict[str, type] = {"colour": ColourSpec, "stereo": StereoSpec, "structured_light": StructuredLightSpec,
                                 "tracker": TrackerSpec}


@dataclass(frozen=True)
class VariabilityModel:
    """A protocol's variability at one level: its values and its sensors (empty at ``none``)."""

    protocol: str
    level: str
    values: tuple[Value, ...]
    sensing: dict[str, Any]
    session_trials: int = 20
    only: frozenset[str] | None = None
    """The groups that vary (``paper:GROUP,...``); None: all of them."""

    def nominal(self, per: tuple[str, ...] = ("trial", "session")) -> TrialDraw:
        """Every value (of the kinds ``per``) at its nominal."""
        return {value.name: float(value.nominal) for value in self.values if value.per in per}

    def draw(self, rng: np.random.Generator, session_rng: np.random.Generator | None = None) -> TrialDraw:
        """One trial's values in the file's order: per-trial values from ``rng``, then per-session ones from
        ``session_rng`` (default: further draws of ``rng``), so the per-trial values do not depend on it; at
        level ``none`` the nominal values, consuming nothing. Per-action values are :meth:`draw_action`'s."""
        if self.level == "none":
            return self.nominal()
        drawn = {value.name: round(value.draw(rng), 9) for value in self.values if value.per == "trial"}
        session_rng = rng if session_rng is None else session_rng
        drawn.update({value.name: round(value.draw(session_rng), 9) for value in self.values if value.per == "session"})
        return self._restrict({value.name: drawn[value.name] for value in self.values if value.name in drawn})

    def draw_action(self, rng: np.random.Generator) -> TrialDraw:
        """The per-action values (``per: action``) of one action of a trial (e.g. one pull)."""
        if self.level == "none":
            return self.nominal(("action",))
        return self._restrict({value.name: round(value.draw(rng), 9) for value in self.values if value.per == "action"})

    def groups(self) -> frozenset[str]:
        """The groups of its values and sensors (what ``paper:GROUP,...`` may name)."""
        return frozenset(value.group for value in self.values) | frozenset(self.sensing)

    def _restrict(self, drawn: TrialDraw) -> TrialDraw:
        """``drawn`` with the values outside :attr:`only` back at their nominal."""
        if self.only is None:
            return drawn
        held = {value.name: float(value.nominal) for value in self.values if value.group not in self.only}
        return {name: held.get(name, number) for name, number in drawn.items()}

    def session_generator(self, session_seed: int, trial_index: int) -> np.random.Generator:
        """The generator of the lighting session trial ``trial_index`` belongs to."""
        return stream(session_seed, f"session/{trial_index // self.session_trials}")

    def sensor(self, name: str) -> Any | None:
        """The spec of sensor ``name``, or None where it is clean (always at level ``none``)."""
        return self.sensing.get(name)


def stream(seed: int, name: str) -> np.random.Generator:
    """An independent generator for ``name`` (e.g. ``"draw"``, ``"sensing"``) of a trial or session ``seed``."""
    return np.random.default_rng(np.random.SeedSequence([int(seed), zlib.crc32(name.encode())]))


def check_level(level: str, protocol: str | None = None) -> str:
    """``level`` (``none``, ``paper`` or ``paper:GROUP,...``, whose groups ``protocol``'s model must have), or
    InputError naming the levels or the groups."""
    base, _, groups = level.partition(":")
    if base not in LEVELS or (":" in level and (base != "paper" or not all(groups.split(",")))):
        raise InputError(f"--variability must be one of {', '.join(LEVELS)} or paper:GROUP,..., got {level!r}")
    if groups and protocol is not None:
        load_model(protocol, level)
    return level


def add_variability_argument(group: argparse._ArgumentGroup) -> None:
    """The ``--variability`` option of a protocol that has a model."""
    group.add_argument("--variability", metavar="{none,paper}[:GROUPS]",
                       help="trial-to-trial variability: paper (the rig's physical variability, "
                            "docs/variability.md), none (the clean rig), or paper:GROUP,... to vary only those "
                            "groups, e.g. paper:placement,light (default paper)")


def load_model(protocol: str, level: str) -> VariabilityModel:
    """The variability model of ``protocol`` at ``level`` (``none``, ``paper`` or ``paper:GROUP,...``)."""
    base, _, groups = check_level(level).partition(":")
    model = _load(protocol, base)
    if not groups:
        return model
    only = frozenset(groups.split(","))
    unknown = sorted(only - model.groups())
    if unknown:
        raise InputError(f"--variability {level}: {protocol} has no group {', '.join(map(repr, unknown))}; "
                         f"its groups: {', '.join(sorted(model.groups()))}")
    return replace(model, level=level, only=only,
                   sensing={name: spec for name, spec in model.sensing.items() if name in only})


@cache
def _load(protocol: str, level: str) -> VariabilityModel:
    path = resources.files("recorder") / "assets" / "variability" / f"{protocol}.yaml"
    if not path.is_file():
        raise InputError(f"no variability model for protocol {protocol!r}")
    data = yaml.safe_load(path.read_text())
    where = f"variability/{protocol}.yaml"
    values = tuple(_value(name, entry, where) for name, entry in (data.get("values") or {}).items())
    sensing = {} if level == "none" else {name: _sensor(name, entry, where)
                                          for name, entry in (data.get("sensors") or {}).items()}
    return VariabilityModel(protocol, level, values, sensing, int(data.get("session_trials", 20)))


def _value(name: str, entry: dict[str, Any], where: str) -> Value:
    try:
        value = Value(name=name, **{key: (float(v) if isinstance(v, int) else v) for key, v in entry.items()})
    except TypeError as error:
        raise ValueError(f"{where}: value {name!r} is malformed: {error}") from None
    if value.distribution not in ("normal", "lognormal", "uniform") or not str(value.source).strip():
        raise ValueError(f"{where}: value {name!r} needs a distribution (normal, lognormal, uniform) and a source")
    return value


def _sensor(name: str, entry: dict[str, Any], where: str) -> Any:
    entry = dict(entry)
    kind = SENSOR_KINDS.get(entry.pop("kind", ""))
    if kind is None or not str(entry.get("source", "")).strip():
        raise ValueError(f"{where}: sensor {name!r} needs a kind ({', '.join(SENSOR_KINDS)}) and a source")
    known = {f.name for f in fields(kind)}
    return kind(**{key: (tuple(v) if isinstance(v, list) else v) for key, v in entry.items() if key in known})


def sources(protocol: str) -> dict[str, str]:
    """Every value and sensor parameter of ``protocol``'s model with its source (for docs and tests)."""
    model = load_model(protocol, "paper")
    found = {value.name: value.source for value in model.values}
    found.update({f"sensor.{name}": spec.source for name, spec in model.sensing.items()})
    return found


# --- applying a draw -----------------------------------------------------------------------------------


def vary_object(spec: ObjectSpec, draw: TrialDraw, prefix: str = "object") -> ObjectSpec:
    """``spec`` with the mass, friction, restitution and rolling resistance scaled as ``draw`` says
    (``<prefix>.mass_scale``, ``.friction_scale``, ``.restitution_scale``, ``.rolling_resistance_scale``)."""
    def scale(name: str) -> float:
        return float(draw.get(f"{prefix}.{name}_scale", 1.0))
    friction = scale("friction")
    return replace(spec, mass=spec.mass * scale("mass"), static_friction=spec.static_friction * friction,
                   dynamic_friction=spec.dynamic_friction * friction,
                   restitution=float(np.clip(spec.restitution * scale("restitution"), 0.0, 1.0)),
                   rolling_resistance=spec.rolling_resistance * scale("rolling_resistance"))


def sun(direction: tuple[float, float, float], colour: tuple[float, float, float],
        ambient: tuple[float, float, float], draw: TrialDraw) -> dict[str, tuple[float, float, float]]:
    """The stage's light turned and dimmed as ``draw`` says (``light.azimuth_deg`` and ``light.elevation_deg``
    turn the sun's direction, its elevation kept between 10° and 90°; ``light.intensity_scale`` and
    ``light.ambient_scale`` scale the sun and the ambient light), as StageSpec fields."""
    turn, lift = draw.get("light.azimuth_deg", 0.0), draw.get("light.elevation_deg", 0.0)
    d = np.asarray(direction, dtype=np.float64)
    if turn or lift:
        horizontal = float(np.hypot(d[0], d[1]))
        azimuth = np.arctan2(d[1], d[0]) + np.deg2rad(turn)
        elevation = float(np.clip(np.arctan2(-d[2], horizontal) + np.deg2rad(lift), np.deg2rad(10.0), np.pi / 2))
        d = float(np.linalg.norm(d)) * np.array([np.cos(elevation) * np.cos(azimuth),
                                                 np.cos(elevation) * np.sin(azimuth), -np.sin(elevation)])
    intensity, fill = draw.get("light.intensity_scale", 1.0), draw.get("light.ambient_scale", 1.0)
    return {"sun_direction": tuple(float(v) for v in d),
            "sun_colour": tuple(float(c * intensity) for c in colour),
            "ambient": tuple(float(a * fill) for a in ambient)}


# --- sensing -------------------------------------------------------------------------------------------

_LEVELS_OUT = 4096
"""Linear-light levels of the output look-up table (finer than 8 bits everywhere on the curve)."""


def noisy_colour(image: np.ndarray, rng: np.random.Generator, spec: ColourSpec) -> np.ndarray:
    """``image`` (uint8, (H, W, 3) RGB or (H, W) mono) as the camera of ``spec`` would read it: light scaled by
    the exposure and white-balance gains, then shot noise (Poisson, drawn in its Gaussian form: above a few
    electrons they agree) and read noise, in electrons of a ``full_well_e`` pixel, re-encoded with ``gamma``.

    The output pixel depends only on the input value, its channel and the noise draw, so the whole chain is one
    table lookup per pixel (:func:`_colour_table`), indexed by the pixel and one random byte: the byte picks one
    of 256 equally likely quantiles of the standard normal (scaled to unit variance; the tails are cut at
    2.9 sigma). Drawing floats and computing per pixel cost 3x more, a third of a recorded frame at 640x480."""
    channels = 3 if image.ndim == 3 else 1
    table = _colour_table(spec, channels)
    draw = np.frombuffer(rng.bytes(image.size), dtype=np.uint8).reshape(image.shape)
    index = (image.astype(np.uint32) << 8) | draw
    if channels == 3:
        index += np.arange(3, dtype=np.uint32) << 16
    return table[index]


_NORMAL_QUANTILES = ndtri((np.arange(256) + 0.5) / 256)
_NORMAL_QUANTILES /= _NORMAL_QUANTILES.std()


@lru_cache(maxsize=8)  # one per camera and trial exposure; a session's cameras reuse theirs
def _colour_table(spec: ColourSpec, channels: int) -> np.ndarray:
    """The output value of every (channel, input value, noise quantile), flat: ``[c << 16 | value << 8 | q]``."""
    gains = spec.exposure * (np.asarray(spec.white_balance, dtype=np.float64) if channels == 3 else np.ones(1))
    electrons = ((np.arange(256) / 255.0) ** spec.gamma)[None, :] * spec.full_well_e * gains[:, None]
    sigma = np.sqrt(electrons + spec.read_noise_e**2)
    light = electrons[:, :, None] + sigma[:, :, None] * _NORMAL_QUANTILES[None, None, :]
    levels = np.clip(light * ((_LEVELS_OUT - 1) / spec.full_well_e), 0, _LEVELS_OUT - 1)
    encode = np.round(255.0 * (np.arange(_LEVELS_OUT) / (_LEVELS_OUT - 1)) ** (1.0 / spec.gamma)).astype(np.uint8)
    return encode[(levels + 0.5).astype(np.int32)].ravel()


def stereo_depth(depth_m: np.ndarray, rng: np.random.Generator, spec: StereoSpec) -> np.ndarray:
    """A stereo camera's range image of ``depth_m`` (metres, NaN = no return): disparity ``f·b/z`` plus matching
    noise, rounded to the sub-pixel step, back to depth; holes along depth edges and beyond the range."""
    fb = spec.focal_px * spec.baseline_m
    return _from_disparity(depth_m, rng, fb, spec.matching_sigma_px, spec.subpixel_px, spec.edge_jump_m,
                           spec.edge_width, spec.edge_hole_probability, 0.0, spec.max_range_m)


def structured_light_depth(depth_m: np.ndarray, rng: np.random.Generator, spec: StructuredLightSpec, *,
                           intensity: np.ndarray | None = None) -> np.ndarray:
    """A Kinect-v1-like range image of ``depth_m`` (metres, NaN = no return): axial noise of total sigma
    ``axial_k·z²`` (matching noise plus the disparity step, after Khoshelham & Elberink 2012), depth on a
    coarser lateral grid, holes at depth edges, on dark surfaces (where ``intensity`` is given) and outside
    the range."""
    depth = np.asarray(depth_m, dtype=np.float32)
    step = spec.lateral_step_px
    if step > 1:
        coarse = depth[::step, ::step]
        depth = np.repeat(np.repeat(coarse, step, axis=0), step, axis=1)[: depth_m.shape[0], : depth_m.shape[1]]
    fb = spec.focal_px * spec.baseline_m
    # The total disparity sigma is axial_k·f·b; the rounding to subpixel_px adds step²/12 of variance.
    total = spec.axial_k * fb
    matching = float(np.sqrt(max(total**2 - spec.subpixel_px**2 / 12.0, 0.0)))
    noisy = _from_disparity(depth, rng, fb, matching, spec.subpixel_px, spec.edge_jump_m, spec.edge_width,
                            spec.edge_hole_probability, spec.min_range_m, spec.max_range_m)
    if intensity is not None and spec.dark_hole_probability > 0:
        dark = (np.asarray(intensity) < spec.dark_level) & (rng.random(depth.shape) < spec.dark_hole_probability)
        noisy[dark] = np.nan
    return noisy


def _from_disparity(depth: np.ndarray, rng: np.random.Generator, fb: float, sigma_px: float, step_px: float,
                    edge_jump: float, edge_width: int, edge_hole_probability: float, min_range: float,
                    max_range: float) -> np.ndarray:
    valid = np.isfinite(depth) & (depth > 0)
    disparity = np.where(valid, fb / np.where(valid, depth, 1.0), 0.0).astype(np.float64)
    disparity += sigma_px * rng.standard_normal(depth.shape)
    if step_px > 0:
        disparity = np.round(disparity / step_px) * step_px
    holes = ~valid | ~(disparity > 0)
    noisy = (fb / np.where(holes, 1.0, disparity)).astype(np.float32)
    holes |= (noisy > max_range) | (noisy < min_range)
    if edge_hole_probability > 0:
        holes |= depth_edges(depth, edge_jump, edge_width) & (rng.random(depth.shape) < edge_hole_probability)
    noisy[holes] = np.nan
    return noisy


def tracker_noise(position: np.ndarray, orientation: np.ndarray, rng: np.random.Generator,
                  spec: TrackerSpec) -> tuple[np.ndarray, np.ndarray]:
    """A tracker's reading of a pose: ``position`` (m) plus N(0, position_m) per axis and the unit quaternion
    ``orientation`` (w, x, y, z) turned by a small rotation of N(0, orientation_deg) per axis."""
    noisy_position = np.asarray(position, dtype=np.float64) + spec.position_m * rng.standard_normal(3)
    rotation = np.deg2rad(spec.orientation_deg) * rng.standard_normal(3)
    angle = float(np.linalg.norm(rotation))
    axis = rotation / angle if angle > 0 else np.zeros(3)
    turn = np.array([np.cos(angle / 2), *(np.sin(angle / 2) * axis)])
    q = np.asarray(orientation, dtype=np.float64)
    w1, x1, y1, z1 = turn
    w2, x2, y2, z2 = q
    product = np.array([w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2, w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                        w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2, w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2])
    return noisy_position, product / np.linalg.norm(product)
