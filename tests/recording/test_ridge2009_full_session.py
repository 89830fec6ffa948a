"""The full default ridge2009 session (8 objects × 20 pushes, seed 0): slow, run with ``make test-slow``.

Physics is replayed without rendering (it is identical: rendering never touches the simulation, and the
recorded session is checked against the replay), so the statistics are those of the real session.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from recorder_probe import Probe, travel

from afford_data import messages, pipeline
from afford_data.reader import open_bag
from recorder import ridge2009
from recorder.session import trial_seed

pytestmark = pytest.mark.slow
SEED = 0


@pytest.fixture(scope="module")
def replays() -> list[tuple[ridge2009.Push, Probe]]:
    config = ridge2009.DEFAULT
    result = []
    for index in range(config.trials):
        push = ridge2009.Push(config, config.trial(index)[0], trial_seed(SEED, index), render=False)
        probe = Probe()
        push.run(probe)
        result.append((push, probe))
    return result


def distances(replays) -> dict[str, list[float]]:
    by_affordance: dict[str, list[float]] = {"roll": [], "slide": []}
    for push, probe in replays:
        by_affordance[ridge2009.AFFORDANCES[push.spec.id]].append(travel(push, probe))
    return by_affordance


def test_rolling_objects_travel_further_than_every_sliding_object(replays) -> None:
    travelled = distances(replays)
    furthest_slide = max(travelled["slide"])
    beaten = np.mean([roll > furthest_slide for roll in travelled["roll"]])
    print(f"\nroll {np.mean(travelled['roll']):.3f} m (min {min(travelled['roll']):.3f}), slide "
          f"{np.mean(travelled['slide']):.3f} m (max {furthest_slide:.3f}); {beaten:.1%} of rolls beat every slide")
    assert beaten >= 0.95


def test_nothing_sinks_the_arm_stays_off_the_table_and_on_the_line(replays) -> None:
    rms = []
    for push, probe in replays:
        assert probe.lowest > -1e-3, push.spec.id
        assert probe.arm_table_contacts == 0 and probe.fingertip_clearance > 0.005, push.spec.id
        rms.append(float(np.sqrt(np.mean(np.square(probe.line_errors)))))
        assert max(probe.tilt) < 2.0
    print(f"\nEE line RMS: mean {np.mean(rms) * 1000:.3f} mm, worst {max(rms) * 1000:.3f} mm")
    assert max(rms) < 0.005


def test_the_recorded_session_passes_doctor_and_matches_the_replay(replays, tmp_path_factory) -> None:
    out = tmp_path_factory.mktemp("full") / "session"
    session = ridge2009.record_session(out, seed=SEED, workers=2)
    failed = [c for c in pipeline.doctor(session) if not c.ok]
    assert not failed, failed[:5]
    state = json.loads((session / "session.json").read_text())
    assert len(state["trials"]) == 160
    for index, (push, _) in enumerate(replays):
        with open_bag(session / f"trial-{index:05d}.mcap") as bag:
            *_, (_, _, last) = bag.messages(["/groundtruth/objects"])
        final = messages.pose_arrays(last.pose)[0]
        assert np.allclose(final, push.object.pose.p, atol=1e-6), index


def test_the_ray_executor_records_the_same_bytes(tmp_path: Path) -> None:
    pytest.importorskip("ray")
    options = {"quick": True, "objects": "tea_box,sprite_can", "seed": 2}
    local = ridge2009.record_session(tmp_path / "local" / "s", **options)
    remote = ridge2009.record_session(tmp_path / "ray" / "s", executor="ray", workers=2, **options)
    for name in ("trial-00000.mcap", "trial-00001.mcap"):
        with open_bag(local / name) as a, open_bag(remote / name) as b:
            assert [(t, n, messages.serialize(m)) for t, n, m in a.messages()] == \
                [(t, n, messages.serialize(m)) for t, n, m in b.messages()]
