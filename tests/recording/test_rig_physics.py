"""Physics of the ridge2009 push without rendering: every object pushed once (about a second in all).

Rolling objects travel further than every sliding one; nothing sinks into the table; the arm never touches
it; the fingertips follow the commanded line within 5 mm RMS with the fingers pointing down.
"""

from __future__ import annotations

import numpy as np
import pytest
from recorder_probe import Probe, travel

from recorder import ridge2009


@pytest.fixture(scope="module")
def pushes() -> dict[str, tuple[ridge2009.Push, Probe]]:
    # The clean rig's mechanics (with variability a can at 12 degrees of yaw rolls 15 cm off the push line and may
    # still roll at the time limit; what the draws do is test_variability.py's).
    config = ridge2009.make_config(variability="none")
    result = {}
    for index, object_id in enumerate(ridge2009.AFFORDANCES):
        push = ridge2009.Push(config, object_id, seed=index, render=False)
        probe = Probe()
        push.run(probe)
        result[object_id] = (push, probe)
    return result


def test_rolling_objects_travel_further_than_every_sliding_one(pushes) -> None:
    rolled = {k: travel(*v) for k, v in pushes.items() if ridge2009.AFFORDANCES[k] == "roll"}
    slid = {k: travel(*v) for k, v in pushes.items() if ridge2009.AFFORDANCES[k] == "slide"}
    assert min(rolled.values()) > 1.5 * max(slid.values()), (rolled, slid)
    assert min(slid.values()) > 0.08, "sliding objects are pushed along with the fingers"


def test_objects_end_at_rest_pushed_along_x(pushes) -> None:
    for object_id, (push, _) in pushes.items():
        assert push.at_rest(), object_id
        displacement = push.stage.to_table(push.object.pose.p)[:2] - np.array(ridge2009.OBJECT_START)
        assert displacement[0] > 0.08 and abs(displacement[1]) < 0.05, (object_id, displacement)


def test_no_object_sinks_into_the_table(pushes) -> None:
    for object_id, (_, probe) in pushes.items():
        assert probe.lowest > -1e-3, f"{object_id} sank {-probe.lowest * 1000:.2f} mm into the table"


def test_the_arm_never_touches_the_table(pushes) -> None:
    for object_id, (_, probe) in pushes.items():
        assert probe.arm_table_contacts == 0, object_id
        assert probe.fingertip_clearance > 0.005, object_id


def test_the_fingertips_follow_the_line_with_the_fingers_down(pushes) -> None:
    for object_id, (_, probe) in pushes.items():
        rms = float(np.sqrt(np.mean(np.square(probe.line_errors))))
        assert rms < 0.005, f"{object_id}: {rms * 1000:.2f} mm RMS off the line"
        assert max(probe.tilt) < 2.0, f"{object_id}: fingers tilted {max(probe.tilt):.2f}°"


def test_the_push_has_the_configured_speed(pushes) -> None:
    push, probe = pushes["book"]
    length = ridge2009.PUSH_END_X - ridge2009.PUSH_START_X
    steps = len(probe.line_errors)
    duration = steps * push.stage.spec.timestep
    ramp = push.push_speed / 1.0  # 1 m/s² ramps at either end; the speed is the config's times the trial's draw
    assert duration == pytest.approx(length / push.push_speed + ramp, abs=2 * push.stage.spec.timestep)
