"""The recorder's half of hermans2011's closed loop (the loop is ``afford_data.closed_loop``): the clean-up task
the paper's introduction and section VI name ("classification online to inform behavior selection for
performing a cleanup task of placing objects within a specified region of the floor"): the new objects to
clean up and the trial that performs each chosen behaviour.

The new objects: a viewing session of the dataset's instances on a session seed of its own (fresh placement,
viewpoint, light and tracker error), ``trials`` pictures an instance (1: the robot predicts from one image), on
the dataset's rig (picture size, render preset, image codec, variability); and a behaviour session of the same
instances on another seed of its own, which labels those pictures with the affordances the new attempts find
(the converter refuses pictures without them; the learner's half compares a choice from these true
affordances).

The clean-up: the object lies on the floor at the world origin as a behaviour attempt's does
(:class:`recorder.hermans2011_behaviours.Trying`), the robot coming in along the *clean-up direction* ``u``
(an approach of :data:`recorder.hermans2011.APPROACHES_DEG` in the object's frame, drawn per picture). The
target region is the floor from :data:`REGION_DISTANCE_M` to :data:`REGION_DISTANCE_M` + :data:`REGION_DEPTH_M`
ahead of the object's centre along ``u``, up to :data:`REGION_HALF_WIDTH_M` either side of the approach line: a
1 m × 0.6 m patch where objects are put away (why 0.4 m: the behaviours place the object at :data:`PLACE_M` =
0.5 m, the haul the behaviour attempts verified carrying and dragging over, and the line 0.1 m short of it is
the shortfall those attempts allow, 20 %; why bounded: "within a specified region", and an unbounded zone let a
ball knocked towards it count as put away however far it rolled, so pushing cleaned up everything and no choice
could beat it; this floor has no rolling resistance, so a pushed or shoved ball rolls out of the patch). The clean-up
behaviours, each the behaviour rig's motion carried on to the region (:data:`CLEANUP_AFFORDANCES`):

- ``carry``: grasp and lift it, drive until it is over :data:`PLACE_M`, put it down, open, back off;
- ``push``: the back plate drives on with the object until its centre would be at :data:`PLACE_M`;
- ``drag``: approach from the far side (beyond the region, heading against ``u``), grasp, reverse until it
  is at :data:`PLACE_M`, open;
- ``shove``: hit it at the shove speed, brake, and let it roll (:data:`WATCH_S`).

A clean-up succeeds if, :data:`WATCH_S` after the behaviour's last move, the object's centre lies in the
region, it is upright (its centre's height changed by less than a quarter of its height, the behaviour rig's
rule) and the base never tipped beyond the rig's :data:`recorder.hermans2011_behaviours.TIPPED_DEG`. Every
clean-up behaviour is performed on every picture's object (physics only, about a CPU-second each), so one run
gives the chosen behaviour's outcome, every alternative's, and hence the random choice's exact expectation and
the oracle's. Each picture's situation (the object's yaw as set down, the robot's heading and offset on its way
in, floor friction, squeeze, wheel speed: :func:`recorder.hermans2011_behaviours.attempt_draw`) is drawn once
from its seed at the rig's variability level and shared by all four behaviours, so they are compared on the
same object as it lies. The region and the success are measured in the world frame, on the nominal clean-up
direction: a robot that drifted on its way in may miss it.
"""

from __future__ import annotations

import zlib
from collections.abc import Mapping
from functools import partial
from typing import Any

import numpy as np

from afford_data.closed_loop import OnlinePlan
from afford_data.errors import InputError
from afford_data.schemas import HERMANS2011_CLEANUP
from recorder import hermans2011
from recorder.episode import Observer
from recorder.hermans2011_behaviours import (
    AFFORDANCES,
    AFTER_S,
    GRASP_X,
    GRIP_S,
    HAUL_SPEED,
    PLATE_FRONT,
    PUSH_SPEED,
    SHOVE_FOLLOW_M,
    SHOVE_SPEED,
    TIPPED_DEG,
    Quiet,
    Trying,
    attempt_draw,
)
from recorder.variability import TrialDraw

CLEANUP_BEHAVIOURS = HERMANS2011_CLEANUP
"""The behaviours that can move an object into the region (the contract's, shared with the learner's half)."""
CLEANUP_AFFORDANCES = {behaviour: AFFORDANCES[behaviour] for behaviour in CLEANUP_BEHAVIOURS}
"""The affordance whose presence says each clean-up behaviour can work (carryable, pushable, dragable, rollable)."""
REGION_DISTANCE_M, REGION_DEPTH_M, REGION_HALF_WIDTH_M = 0.4, 0.6, 0.5
"""The region's near edge ahead of the object's centre along the clean-up direction, its depth along it and its
half width across (module docstring)."""
PLACE_M = 0.5
"""Where push, carry and drag put the object's centre along the clean-up direction."""
BACK_OFF_M = 0.3
"""How far the base reverses after putting a carried object down (its paddles clear of it)."""
WATCH_S = 3.0
"""The wait after a behaviour's last move before its outcome is measured (a shoved object rolls meanwhile)."""
VIEWS_PER_INSTANCE = 1
"""Pictures of each instance to choose from (one: the robot predicts from one image)."""
ONLINE_STREAM = 2
"""Tag of the online seeds' stream, ``SeedSequence([seed, ONLINE_STREAM, crc32(name)])`` (mar2015's is 1)."""


def online_seed(seed: int, name: str) -> int:
    """A seed of ``name`` (a session, or a picture's clean-up) in a stream of ``seed`` apart from the dataset's."""
    return int(np.random.SeedSequence([seed, ONLINE_STREAM, zlib.crc32(name.encode())]).generate_state(1)[0])


def plan(table: Any, *, seed: int = 0, quick: bool = False, rig: Mapping[str, Any] | None = None,
         trials: int | None = None) -> OnlinePlan:
    """A viewing session (``trials`` pictures an instance, default :data:`VIEWS_PER_INSTANCE`) and a behaviour
    session of the dataset ``table``'s instances, on seeds of their own and the rig of the recorder config
    ``rig`` (None: the default rig, or the quick one with ``quick``)."""
    views = trials if trials is not None else VIEWS_PER_INSTANCE
    if views < 1:
        raise InputError(f"pictures per instance must be at least 1, got {views}")
    instances = sorted(set(table.column("instance").tolist()))
    rig_options = {} if rig is None else _rig_options(rig)
    config = hermans2011.make_config(quick=quick, instances=instances, views=views, **rig_options)
    seeds = {name: online_seed(seed, name) for name in ("views", "behaviours")}
    sessions = {"views": {"seed": seeds["views"], "instances": instances, "views": views, **rig_options},
                "behaviours": {"seed": seeds["behaviours"], "instances": instances, "behaviours": True,
                               **rig_options}}
    details = {
        "views_per_instance": views, "instances": len(instances),
        "rig": {"resolution": list(config.resolution), "render": config.render, "image_codec": config.image_codec,
                "variability": config.variability},
        "region": {"distance_m": REGION_DISTANCE_M, "depth_m": REGION_DEPTH_M, "half_width_m": REGION_HALF_WIDTH_M,
                   "place_m": PLACE_M},
        "behaviours": {behaviour: CLEANUP_AFFORDANCES[behaviour] for behaviour in CLEANUP_BEHAVIOURS},
        "session_seeds": seeds,
        "seeds": f"session seeds SeedSequence([seed, {ONLINE_STREAM}, crc32(name)]) for views and behaviours; a "
                 f"picture's clean-up seed SeedSequence([seed, {ONLINE_STREAM}, crc32(sample_id)]) draws its "
                 "approach and its situation",
    }
    return OnlinePlan(sessions=sessions, perform=partial(perform, seed=seed, level=config.variability),
                      details=details)


def perform(table: Any, actions: list[str], *, seed: int = 0, level: str = "none") -> list[dict[str, Any]]:
    """Per row of the online ``table``: every clean-up behaviour performed on its instance in its situation
    (:func:`situation`), the outcome of each, and which was ``actions``' choice."""
    rows = zip(table.column("sample_id").tolist(), table.column("instance").tolist(), actions, strict=True)
    outcomes = []
    for sample_id, instance, action in rows:
        if action not in CLEANUP_BEHAVIOURS:
            raise InputError(f"a clean-up behaviour must be one of {', '.join(CLEANUP_BEHAVIOURS)}, got {action!r}")
        approach, draw = situation(online_seed(seed, sample_id), level)
        tried = {behaviour: clean_up(instance, behaviour, approach, draw, level=level)
                 for behaviour in CLEANUP_BEHAVIOURS}
        outcomes.append({"approach_deg": approach, "chosen": action,
                         "success": {b: bool(t["success"]) for b, t in tried.items()},
                         "measures": {b: {k: v for k, v in t.items() if k != "success"} for b, t in tried.items()}})
    return outcomes


def situation(seed: int, level: str) -> tuple[float, dict[str, float]]:
    """A picture's clean-up approach (one of :data:`recorder.hermans2011.APPROACHES_DEG`, uniformly) and its
    situation at variability ``level`` (the behaviour attempts' model), from its clean-up ``seed``."""
    approaches = hermans2011.APPROACHES_DEG
    approach = float(approaches[np.random.default_rng(np.random.SeedSequence([seed, 0])).integers(len(approaches))])
    return approach, attempt_draw(level, seed)


def clean_up(instance_id: str, behaviour: str, approach_deg: float, draw: TrialDraw | None = None, *,
             level: str = "none", distance_m: float = REGION_DISTANCE_M) -> dict[str, Any]:
    """Perform the clean-up ``behaviour`` on ``instance_id`` along ``approach_deg`` (in the object's frame) in
    the situation ``draw`` (None: nominal) drawn at ``level``, the region's boundary ``distance_m`` ahead; its
    measures, with ``success`` (module docstring). Physics only, nothing recorded."""
    cleaning = CleanUp(instance_id, behaviour, approach_deg, draw, level=level, distance_m=distance_m)
    cleaning.run(Quiet())
    assert cleaning.outcome is not None
    return {"success": cleaning.outcome.success, **cleaning.outcome.measures}


class CleanUp(Trying):
    """One clean-up of ``instance_id`` with ``behaviour`` along ``approach_deg``: the behaviour rig's episode with
    its push, shove, carry and drag carried on to the target region (module docstring)."""

    def __init__(self, instance_id: str, behaviour: str, approach_deg: float, draw: TrialDraw | None = None, *,
                 level: str = "none", distance_m: float = REGION_DISTANCE_M) -> None:
        if behaviour not in CLEANUP_BEHAVIOURS:
            raise InputError(f"a clean-up behaviour must be one of {', '.join(CLEANUP_BEHAVIOURS)}, got "
                             f"{behaviour!r}")
        heading = np.deg2rad(approach_deg)
        self.toward = np.array([np.cos(heading), np.sin(heading)])
        """The clean-up direction ``u``: from the object's centre towards the region (world frame)."""
        self.distance_m = float(distance_m)
        # drag comes in from beyond the region, heading against u
        robot_approach = approach_deg + 180.0 if behaviour == "drag" else approach_deg
        super().__init__(instance_id, behaviour, robot_approach, draw, level)
        self.sign = -1.0 if behaviour == "drag" else 1.0
        """The robot's drive coordinate of a point ``d`` along ``u`` is ``sign * d``."""

    def _outcome(self, observer: Observer) -> dict[str, Any]:
        """Watch :data:`WATCH_S`, then where the object lies against the region, and the success."""
        self._for(WATCH_S, observer)
        m = self._posture()
        centre = np.asarray(self.object.pose.p[:2], dtype=np.float64)
        along, across = float(centre @ self.toward), float(centre @ np.array([-self.toward[1], self.toward[0]]))
        m.update(object_toward_m=along, object_beside_m=across, base_tipped_deg=self.tipped,
                 in_region=self.distance_m <= along <= self.distance_m + REGION_DEPTH_M
                 and abs(across) <= REGION_HALF_WIDTH_M)
        m["success"] = m["in_region"] and m["upright"] and self.tipped < TIPPED_DEG
        return m

    def _push(self, observer: Observer) -> dict[str, Any]:
        # the near face leads the centre by -near_face: the plate stops where the centre is at PLACE_M
        arrived = self._drive(PLACE_M + self.near_face - PLATE_FRONT, PUSH_SPEED, observer)
        return {**self._outcome(observer), "arrived": arrived}

    def _carry(self, observer: Observer) -> dict[str, Any]:
        grasp = self._grasp(observer, lift=True)
        arrived = self._drive(PLACE_M - GRASP_X, HAUL_SPEED, observer)
        self._put_down(observer)
        self._drive(PLACE_M - GRASP_X - BACK_OFF_M, HAUL_SPEED, observer, reverse=True)
        return {**self._outcome(observer), "arrived": arrived, "lifted": grasp["lifted"]}

    def _drag(self, observer: Observer) -> dict[str, Any]:
        grasp = self._grasp(observer)
        arrived = self._drive(self.sign * PLACE_M - GRASP_X, HAUL_SPEED, observer, reverse=True)
        self._put_down(observer)
        return {**self._outcome(observer), "arrived": arrived, "grasped": grasp["grasped"]}

    def _shove(self, observer: Observer) -> dict[str, Any]:
        goal = self.near_face + SHOVE_FOLLOW_M - PLATE_FRONT
        self._drive(goal + 1.0, SHOVE_SPEED, observer, stop=lambda: self._base_along() >= goal)
        return {**self._outcome(observer), "touched": self.last_contact is not None}

    def _put_down(self, observer: Observer) -> None:
        """Lower the lift and open the paddles."""
        self.robot.grip(lift=0.0, close=hermans2011.FINGER_TRAVEL)
        self._for(hermans2011.LIFT_TRAVEL / hermans2011.LIFT_SPEED + AFTER_S / 2, observer)
        self.robot.grip(lift=0.0, close=0.0)
        self._for(GRIP_S, observer)


def _rig_options(rig: Mapping[str, Any]) -> dict[str, Any]:
    """The recorder options that repeat the rig of a recorded viewing session's ``config``."""
    config = hermans2011.Config.from_json(dict(rig))
    return {"resolution": config.resolution, "render": config.render, "image_codec": config.image_codec,
            "variability": config.variability}
