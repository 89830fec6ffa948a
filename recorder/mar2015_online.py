"""The recorder's half of mar2015's closed loop (paper §III-C; the loop is ``afford_data.closed_loop``): the
new trials the online experiment records and the pull that performs the approach offset the model chose.

For each tool-pose of the dataset, ``trials`` new trials (6, the paper's; 2 with ``quick``) on a session seed
of its own (so new view poses, cube placements and hand-overs) and on the dataset's rig: image size, pull
speed, grasp turn, tracker noise, render preset, image codec and tool set. ``recorder.mar2015.perform_pull``
performs each chosen pull with the new trial's seed and measures the cube's displacement.
"""

from __future__ import annotations

import zlib
from collections.abc import Mapping
from functools import partial
from typing import Any

import numpy as np

from afford_data.closed_loop import OnlinePlan
from afford_data.errors import InputError
from recorder import mar2015

TRIALS_PER_POSE, QUICK_TRIALS_PER_POSE = 6, 2
ONLINE_STREAM = 1
"""Tag of the online sessions' seed stream, ``SeedSequence([seed, ONLINE_STREAM, crc32(tool_pose)])``."""


def session_seed(seed: int, tool_pose: str) -> int:
    """The session seed of ``tool_pose``'s online trials: a stream of ``seed`` apart from the dataset's."""
    entropy = [seed, ONLINE_STREAM, zlib.crc32(tool_pose.encode())]
    return int(np.random.SeedSequence(entropy).generate_state(1)[0])


def plan(table: Any, *, seed: int = 0, quick: bool = False, rig: Mapping[str, Any] | None = None,
         trials: int | None = None) -> OnlinePlan:
    """One session per tool-pose of the dataset ``table``, sorted (so the report's order does not depend on which
    trials a dataset lost), on the rig of the recorder config ``rig`` (None: the default rig, or the quick one
    with ``quick``)."""
    n_trials = trials if trials is not None else QUICK_TRIALS_PER_POSE if quick else TRIALS_PER_POSE
    if n_trials < 1:
        raise InputError(f"trials per tool-pose must be at least 1, got {n_trials}")
    rig_options = {} if rig is None else _rig_options(rig)
    config = mar2015.make_config(quick=quick, trials_per_pose=n_trials, **rig_options)
    pairs = zip(table.column("tool").tolist(), table.column("pose").tolist(), strict=True)
    tool_poses = sorted(set(pairs))
    seeds = {f"{tool}/{pose}": session_seed(seed, f"{tool}/{pose}") for tool, pose in tool_poses}
    sessions = {f"{tool}-{pose}": {"seed": seeds[f"{tool}/{pose}"], "tools": tool, "poses": pose,
                                   "trials_per_pose": n_trials, **rig_options} for tool, pose in tool_poses}
    details = {
        "trials_per_pose": n_trials,
        "rig": {"resolution": list(config.resolution), "pull_speed": config.pull_speed,
                "grasp_turn_deg": config.grasp_turn_deg, "tracker_noise": config.tracker_noise,
                "render": config.render, "image_codec": config.image_codec},
        "session_seeds": seeds,
        "seeds": f"session seed per tool-pose SeedSequence([seed, {ONLINE_STREAM}, crc32(tool_pose)]), "
                 "trial seeds as recorded",
    }
    return OnlinePlan(sessions=sessions, perform=partial(perform, config=config), details=details)


def perform(table: Any, actions: list[int], *, config: mar2015.Config) -> list[dict[str, Any]]:
    """Per row of the online ``table``: the pull from approach offset ``OFFSETS_M[action]`` in the simulator
    with the trial's seed, and the cube's measured displacement."""
    columns = zip(table.column("tool").tolist(), table.column("pose").tolist(), table.column("seed").tolist(),
                  actions, strict=True)
    outcomes = []
    for tool, pose, seed, action in columns:
        offset = mar2015.OFFSETS_M[action]
        outcomes.append({"offset_m": offset,
                         "measured_m": mar2015.perform_pull(tool, pose, offset, int(seed), config=config)})
    return outcomes


def _rig_options(rig: Mapping[str, Any]) -> dict[str, Any]:
    """The recorder options that repeat the rig of a recorded session ``config`` (a noise that a session
    from before its option does not name is the value it was recorded with: the option's old default)."""
    config = mar2015.Config.from_json(dict(rig))
    return {"resolution": config.resolution, "pull_speed": config.pull_speed,
            "grasp_turn": config.grasp_turn_deg, "tracker_noise": config.tracker_noise,
            "render": config.render, "image_codec": config.image_codec, "tool_set": config.tool_set,
            "variability": config.variability}
