"""Observers for the physics tests: a ridge2009 push (start and end, sinking, arm-table contact, tracking
error) and a mar2015 pull (the cube's tilt, hand-cube contact)."""

from __future__ import annotations

import numpy as np

from recorder import mar2015, ridge2009

ARM_LINKS_OFF_THE_TABLE = {"link_column", "link_upper_arm", "link_forearm", "link_wrist", "link_gripper",
                           "link_finger_left", "link_finger_right"}


class Probe:
    """Watches a push: start and end, sinking, arm-table contact, tracking error during the push."""

    def __init__(self) -> None:
        self.start = np.zeros(3)
        self.lowest = np.inf
        self.arm_table_contacts = 0
        self.fingertip_clearance = np.inf
        self.line_errors: list[float] = []
        self.tilt: list[float] = []

    def event(self, push: ridge2009.Push, phase: str) -> None:
        if phase == "pre_capture":
            self.start = push.object.pose.p.copy()

    def stepped(self, push: ridge2009.Push) -> None:
        table_z = push.stage.table_pose.p[2]
        self.lowest = min(self.lowest, push.spec.lowest_z(push.object.pose) - table_z)
        for contact in push.stage.scene.get_contacts():
            names = {contact.bodies[0].entity.name, contact.bodies[1].entity.name}
            if "table" in names and names & ARM_LINKS_OFF_THE_TABLE and any(p.separation < 0 for p in contact.points):
                self.arm_table_contacts += 1
        ee = push.arm.ee_pose()
        self.fingertip_clearance = min(self.fingertip_clearance, ee.p[2] - table_z)
        if push.phase == "action_start":
            line = push.stage.to_world(push.push_start)
            self.line_errors.append(float(np.linalg.norm(ee.p[1:] - line[1:])))
            fingers = ee.to_transformation_matrix()[:3, 2]
            self.tilt.append(float(np.degrees(np.arccos(-fingers[2]))))


def travel(push: ridge2009.Push, probe: Probe) -> float:
    """How far the object moved on the table from its settled start (metres)."""
    return float(np.linalg.norm(push.object.pose.p[:2] - probe.start[:2]))


class Contact(mar2015.Unobserved):
    """A mar2015 observer: the cube's largest tilt (degrees) and the deepest hand-cube contact (m, negative inside)."""

    def __init__(self) -> None:
        self.max_tilt_deg = 0.0
        self.deepest = 0.0

    def stepped(self, trial: mar2015.Trial) -> None:
        up = trial.cube.pose.to_transformation_matrix()[2, 2]
        self.max_tilt_deg = max(self.max_tilt_deg, float(np.degrees(np.arccos(np.clip(up, -1.0, 1.0)))))
        pair = {trial.hand.entity.per_scene_id, trial.cube.per_scene_id}
        for contact in trial.stage.scene.get_contacts():
            if {body.entity.per_scene_id for body in contact.bodies} == pair:
                self.deepest = min(self.deepest, *(point.separation for point in contact.points))
