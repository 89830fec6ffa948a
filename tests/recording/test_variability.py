"""The variability model: it loads for every protocol and level with a source for every value, ``none`` is the
clean rig, ``paper`` draws vary and repeat, the sensing helpers have the published statistics, and a recorded
trial carries its draw in ``/afford/trial``."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from afford_data.errors import InputError
from afford_data.reader import open_bag
from recorder import mar2015, objects, ridge2009, variability
from recorder.scene import placement
from recorder.session import trial_seed

PROTOCOLS = ("ridge2009", "mar2015", "ridge2013", "hermans2011", "hermans2011_behaviours")
PHYSICS_ONLY = {"hermans2011_behaviours"}
"""Models without sensors (hermans2011's behaviour attempts record no images)."""


@pytest.mark.parametrize("protocol", PROTOCOLS)
@pytest.mark.parametrize("level", variability.LEVELS)
def test_the_model_loads_for_every_protocol_and_level(protocol: str, level: str) -> None:
    model = variability.load_model(protocol, level)
    assert model.protocol == protocol and model.level == level and model.values
    assert json.loads(json.dumps(model.draw(np.random.default_rng(0)))) == model.draw(np.random.default_rng(0))
    assert bool(model.sensing) == (level == "paper" and protocol not in PHYSICS_ONLY)


@pytest.mark.parametrize("protocol", PROTOCOLS)
def test_every_value_and_sensor_has_a_source(protocol: str) -> None:
    found = variability.sources(protocol)
    assert len(found) == len(variability.load_model(protocol, "paper").values) + len(
        variability.load_model(protocol, "paper").sensing)
    for name, source in found.items():
        assert len(source.strip()) > 10, name


def test_an_unknown_level_or_protocol_is_an_input_error() -> None:
    with pytest.raises(InputError, match="--variability must be one of none, paper"):
        variability.load_model("ridge2009", "wild")
    with pytest.raises(InputError, match="no variability model"):
        variability.load_model("nosuch", "paper")
    with pytest.raises(InputError, match="--variability"):
        ridge2009.make_config(quick=True, variability="some")


@pytest.mark.parametrize("protocol", PROTOCOLS)
def test_one_group_at_a_time_draws_what_paper_draws_for_it_and_holds_the_rest(protocol: str) -> None:
    paper = variability.load_model(protocol, "paper")
    for group in sorted(paper.groups()):
        only = variability.load_model(protocol, f"paper:{group}")
        full, restricted = paper.draw(np.random.default_rng(3)), only.draw(np.random.default_rng(3))
        nominal = {v.name: v.nominal for v in paper.values}
        assert restricted.keys() == full.keys()
        for name, value in restricted.items():
            assert value == (full[name] if name.split(".")[0] == group else nominal[name]), (group, name)
        action_full = paper.draw_action(np.random.default_rng(4))
        for name, value in only.draw_action(np.random.default_rng(4)).items():
            assert value == (action_full[name] if name.split(".")[0] == group else nominal[name])
        assert set(only.sensing) == ({group} & set(paper.sensing)) and only.level == f"paper:{group}"


def test_an_unknown_group_names_the_known_ones() -> None:
    with pytest.raises(InputError, match="ridge2009 has no group 'lens'; its groups: arm, camera, light"):
        variability.load_model("ridge2009", "paper:placement,lens")
    for level in ("paper:", "none:light", "paper:light,"):
        with pytest.raises(InputError, match="paper:GROUP"):
            variability.load_model("ridge2009", level)
    assert ridge2009.make_config(quick=True, variability="paper:light").variability == "paper:light"
    with pytest.raises(InputError, match="no group 'lens'"):
        ridge2009.make_config(quick=True, variability="paper:lens")


@pytest.mark.parametrize("protocol", PROTOCOLS)
def test_none_draws_the_nominal_values_and_consumes_nothing(protocol: str) -> None:
    model = variability.load_model(protocol, "none")
    rng = np.random.default_rng(5)
    draw = model.draw(rng)
    assert draw == {v.name: v.nominal for v in model.values if v.per != "action"}
    assert all(value == (1.0 if name.endswith(("_scale", "_gain")) else 0.0) for name, value in draw.items())
    assert model.draw_action(rng) == {v.name: v.nominal for v in model.values if v.per == "action"}
    assert rng.random() == np.random.default_rng(5).random()


@pytest.mark.parametrize("protocol", PROTOCOLS)
def test_paper_draws_differ_across_trials_repeat_for_a_seed_and_stay_in_bounds(protocol: str) -> None:
    model = variability.load_model(protocol, "paper")
    draws = [model.draw(variability.stream(trial_seed(1, i), "draw")) for i in range(200)]
    again = [model.draw(variability.stream(trial_seed(1, i), "draw")) for i in range(200)]
    assert draws == again
    for value in model.values:
        if value.per == "action":
            continue
        drawn = np.array([d[value.name] for d in draws])
        assert len(set(drawn)) > 0.9 * len(drawn), value.name  # a few may sit on a clip bound
        assert np.all((drawn >= value.low) & (drawn <= value.high)), value.name
        if value.distribution == "normal":
            assert abs(np.std(drawn) - value.sigma) < 0.25 * value.sigma, value.name


def test_the_session_light_is_shared_by_a_session_and_leaves_the_trial_values_alone() -> None:
    model = variability.load_model("ridge2009", "paper")
    seed = trial_seed(7, 3)
    alone = model.draw(variability.stream(seed, "draw"))
    first = model.draw(variability.stream(seed, "draw"), model.session_generator(7, 3))
    same_session = model.draw(variability.stream(trial_seed(7, 4), "draw"), model.session_generator(7, 4))
    next_session = model.draw(variability.stream(seed, "draw"), model.session_generator(7, model.session_trials))
    light = [name for name in first if name.startswith("light.")]
    assert light and {n: first[n] for n in light} == {n: same_session[n] for n in light}
    assert all(first[n] != next_session[n] for n in light)
    assert {n: v for n, v in first.items() if n not in light} == {n: v for n, v in alone.items() if n not in light}


def test_vary_object_scales_the_nominal_physics() -> None:
    can = objects.get("pepsi_can")
    draw = {"object.mass_scale": 1.05, "object.friction_scale": 0.8, "object.rolling_resistance_scale": 2.0,
            "object.restitution_scale": 1.5}
    varied = variability.vary_object(can, draw)
    assert varied.mass == pytest.approx(can.mass * 1.05)
    assert varied.static_friction == pytest.approx(can.static_friction * 0.8)
    assert varied.dynamic_friction == pytest.approx(can.dynamic_friction * 0.8)
    assert varied.rolling_resistance == pytest.approx(can.rolling_resistance * 2.0)
    assert varied.restitution == pytest.approx(can.restitution * 1.5)
    assert variability.vary_object(can, variability.load_model("ridge2009", "none").draw(None)) == can


# --- sensing -------------------------------------------------------------------------------------------


KINECT = replace(variability.KINECT_V1, edge_hole_probability=0.0)


@pytest.mark.parametrize("z", [1.0, 3.0])
def test_structured_light_axial_sigma_grows_with_the_square_of_range(z: float) -> None:
    depth = np.full((200, 200), z, dtype=np.float32)
    noisy = variability.structured_light_depth(depth, np.random.default_rng(0), KINECT)
    assert np.isfinite(noisy).all()
    measured = float(np.std(noisy - depth))
    assert measured == pytest.approx(KINECT.axial_k * z * z, rel=0.2)
    steps = KINECT.focal_px * KINECT.baseline_m / noisy / KINECT.subpixel_px
    assert np.allclose(steps, np.round(steps), atol=1e-2)  # depths from whole disparity steps


def test_structured_light_misses_returns_at_edges_on_dark_surfaces_and_out_of_range() -> None:
    depth = np.full((40, 40), 1.5, dtype=np.float32)
    depth[:, 20:] = 2.0
    depth[0, 0], depth[0, 1] = 0.3, 6.0
    intensity = np.full((40, 40), 200, dtype=np.uint8)
    intensity[30:, :10] = 5
    spec = variability.StructuredLightSpec(axial_k=0.0016, source="test", edge_hole_probability=1.0,
                                           dark_level=20, dark_hole_probability=1.0, lateral_step_px=2)
    noisy = variability.structured_light_depth(depth, np.random.default_rng(0), spec, intensity=intensity)
    assert np.isnan(noisy[5:25, 19:21]).all() and np.isnan(noisy[30:, :10]).all()
    assert np.isnan(noisy[0, :2]).all()
    assert np.isfinite(noisy[5:25, 2:17]).all() and np.isfinite(noisy[5:25, 23:38]).all()


def test_stereo_depth_has_its_disparity_noise_and_steps() -> None:
    spec = variability.StereoSpec(baseline_m=0.12, matching_sigma_px=0.1, subpixel_px=0.0625, source="test",
                                  focal_px=772.0)
    z = 0.9
    noisy = variability.stereo_depth(np.full((200, 200), z, dtype=np.float32), np.random.default_rng(1), spec)
    fb = spec.focal_px * spec.baseline_m
    expected = z * z / fb * np.hypot(spec.matching_sigma_px, spec.subpixel_px / np.sqrt(12))
    assert float(np.std(noisy - z)) == pytest.approx(expected, rel=0.15)
    steps = fb / noisy / spec.subpixel_px
    assert np.allclose(steps, np.round(steps), atol=1e-2)


def test_noisy_colour_has_shot_and_read_noise_and_the_gains() -> None:
    spec = variability.ColourSpec(full_well_e=15000, read_noise_e=20, source="test")
    grey = np.full((300, 300, 3), 128, dtype=np.uint8)
    noisy = variability.noisy_colour(grey, np.random.default_rng(2), spec).astype(np.float64)
    assert abs(noisy.mean() - 128) < 0.5
    electrons = (128 / 255) ** 2.2 * 15000
    # d(value)/d(electrons) at the grey level, from the encoding curve.
    slope = 255 / 2.2 * (electrons / 15000) ** (1 / 2.2 - 1) / 15000
    assert noisy.std() == pytest.approx(slope * np.sqrt(electrons + 20**2), rel=0.1)
    assert np.array_equal(variability.noisy_colour(grey, np.random.default_rng(2), spec).astype(np.float64), noisy)
    bright = variability.noisy_colour(grey, np.random.default_rng(2), replace(spec, exposure=1.5))
    assert bright.mean() > noisy.mean() + 20
    warm = variability.noisy_colour(grey, np.random.default_rng(2), replace(spec, white_balance=(1.1, 1, 0.9)))
    assert warm[..., 0].mean() > 133 and warm[..., 2].mean() < 123
    mono = variability.noisy_colour(grey[..., 0], np.random.default_rng(2), spec)
    assert mono.shape == (300, 300) and mono.dtype == np.uint8


def test_tracker_noise_has_the_stated_accuracy() -> None:
    rng = np.random.default_rng(3)
    spec = variability.POLHEMUS_PATRIOT
    q = np.array([np.cos(0.3), 0.0, np.sin(0.3), 0.0])
    readings = [variability.tracker_noise(np.array([0.1, 0.2, 0.3]), q, rng, spec) for _ in range(4000)]
    positions = np.array([p for p, _ in readings]) - [0.1, 0.2, 0.3]
    assert np.sqrt(np.mean(positions**2, axis=0)) == pytest.approx([0.0015] * 3, rel=0.1)
    angles = np.array([2 * np.arccos(min(1.0, abs(float(np.dot(r, q))))) for _, r in readings])
    assert np.sqrt(np.mean(angles**2)) == pytest.approx(np.deg2rad(0.4) * np.sqrt(3), rel=0.1)


# --- the rigs ------------------------------------------------------------------------------------------


def test_ridge2009_none_is_the_rig_of_before_and_paper_moves_it() -> None:
    seed = trial_seed(3, 0)
    clean = ridge2009.Push(ridge2009.make_config(quick=True, variability="none"), "book", seed, render=False)
    spec = objects.get("book")
    before = placement((*ridge2009.OBJECT_START, spec.rest_height + 0.0005), 0.0, np.random.default_rng(seed),
                       position_sigma=ridge2009.PLACEMENT_SIGMA, yaw_sigma_deg=ridge2009.YAW_SIGMA_DEG)
    assert np.array_equal(clean.start_pose.p, before.p) and np.array_equal(clean.start_pose.q, before.q)
    assert clean.spec == spec and clean.push_speed == ridge2009.QUICK.push_speed
    varied = ridge2009.Push(ridge2009.make_config(quick=True), "book", seed, render=False)
    assert varied.parameters()["variability"] == {"level": "paper", "draw": varied.draw}
    assert np.allclose(varied.start_pose.p[:2] - clean.start_pose.p[:2],
                       [varied.draw["placement.dx_m"], varied.draw["placement.dy_m"]])
    assert varied.spec.mass == pytest.approx(spec.mass * varied.draw["object.mass_scale"])
    assert varied.push_start[1] == varied.draw["push.line_dy_m"] != 0.0


def test_mar2015_reaches_with_the_trial_bias_and_a_jitter_per_pull() -> None:
    config = mar2015.make_config(quick=True)
    trial = mar2015.Trial(config, "hook", "front", trial_seed(2, 0), render=False)
    draw = trial.draw
    assert trial.parameters()["variability"]["draw"] == draw
    assert trial.cube_spec.mass == pytest.approx(mar2015.cube_spec(trial.tool_set).mass * draw["cube.mass_scale"])
    observer = mar2015.Unobserved()
    trial.settle(observer)
    errors = []
    for index in range(2):
        trial.pull(index, 0.0, observer)
        errors.append(trial.reach_error.copy())
    bias = [draw["reach.bias_x_m"], draw["reach.bias_y_m"], 0.0]
    assert not np.allclose(errors[0], errors[1])
    assert np.all(np.abs(np.array(errors) - bias) <= 0.015)


def test_a_recorded_trial_carries_its_draw_in_the_trial_events(tmp_path: Path) -> None:
    session = ridge2009.record_session(tmp_path / "s", quick=True, objects="book", resolution="64x48",
                                       time_limit=0.5, seed=4)
    config = json.loads((session / "session.json").read_text())["config"]
    assert config["variability"] == "paper"
    with open_bag(session / "trial-00000.mcap") as bag:
        events = [m for topic, _, m in bag.messages() if topic == "/afford/trial"]
    model = variability.load_model("ridge2009", "paper")
    expected = model.draw(variability.stream(trial_seed(4, 0), "draw"), model.session_generator(4, 0))
    for event in events:
        assert json.loads(event.parameters_json)["variability"] == {"level": "paper", "draw": expected}


@pytest.mark.parametrize("protocol", PROTOCOLS)
def test_docs_list_every_value(protocol: str) -> None:
    text = (Path(__file__).parents[2] / "docs" / "variability.md").read_text()
    rows = [line for line in text.splitlines() if line.startswith("| ") and f"| {protocol} |" in line]
    listed = {line.split("|")[1].strip().strip("`").removeprefix("sensor `") for line in rows}
    model = variability.load_model(protocol, "paper")
    assert listed == {v.name for v in model.values} | set(model.sensing)
