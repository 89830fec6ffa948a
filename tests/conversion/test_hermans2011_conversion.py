"""hermans2011 conversion of a tiny real quick recording (two instances, two views each, recorded once per
module, at the quick 384 x 240) joined with a behaviour session (one attempt recorded, the others copies of it
with their stated outcomes): one row per picture with its JPEG, the LAB histogram of that JPEG, attributes and
the affordances of its instance's attempts; bad input is one error line."""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from afford_data import cli
from afford_data.reader import image_pixels, open_bag
from afford_data.schemas import HERMANS2011_IMAGES
from afford_data.tables import read_table
from afford_data.writer import RecordingWriter
from converters import hermans2011 as converter
from learners import hermans2011 as learner
from learners import hermans2011_vision as features
from recorder import hermans2011 as recorder
from recorder import hermans2011_behaviours as behaviours
from recorder import hermans2011_objects as objects
from recorder.session import first_trials

INSTANCES = ("ball_01", "towel_01")
VIEWS = 2
BEHAVING = (*INSTANCES, "box_01")
"""The instances of the behaviour session: the viewed ones and one that was not viewed."""
ATTEMPTS = len(BEHAVING) * len(recorder.BEHAVIOURS) * len(recorder.APPROACHES_DEG)


@pytest.fixture(scope="module")
def session(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return recorder.record_session(tmp_path_factory.mktemp("hermans2011") / "session", quick=True,
                                   instances=",".join(INSTANCES), views=VIEWS, seed=3)


OUTCOMES = {
    "ball_01": {"traverse": (False, False, False)},
    "towel_01": {"shove": (False, False, False), "grasp": (True, False, True)},
}
"""The outcome of each (instance, behaviour) from each approach in the assembled behaviour session (success where
not listed): a ball rolls but is not driven over; a towel is driven over, does not roll, and is grasped from two
approaches of three only (so, by the paper's rule, not graspable). The physics behind such outcomes is tested in
tests/recording/test_hermans2011_behaviours.py; here they are the bags' stated outcomes."""


def stated(instance: str, behaviour: str, approach: int) -> bool:
    return OUTCOMES.get(instance, {}).get(behaviour, (True,) * len(recorder.APPROACHES_DEG))[approach]


def attempt_copy(recorded: Path, target: Path, index: int, instance: str, behaviour: str, approach: int) -> Path:
    """A copy of the recorded attempt ``recorded`` whose ``/afford/trial`` events say it was trial ``index``, an
    attempt of ``behaviour`` on ``instance`` from the ``approach``-th approach with its :func:`stated` outcome;
    the events alone but for trial 0 (what the converter reads: a real robot's bag with the outcomes logged by
    hand is such a bag; copying the 30 Hz state too took 0.2 s a trial)."""
    target.parent.mkdir(parents=True, exist_ok=True)
    with open_bag(recorded, None) as bag, RecordingWriter(target, fsync=False) as writer:
        for topic, log_time, message in bag.messages(None if index == 0 else [converter.TRIAL]):
            if topic == converter.TRIAL:
                parameters = json.loads(message.parameters_json)
                parameters |= {"instance": instance, "behaviour": behaviour,
                               "affordance": behaviours.AFFORDANCES[behaviour],
                               "approach_deg": recorder.APPROACHES_DEG[approach]}
                if "outcome" in parameters:
                    parameters["outcome"]["success"] = stated(instance, behaviour, approach)
                message = dataclasses.replace(message, trial_index=index, object_id=instance, action=behaviour,
                                              parameters_json=json.dumps(parameters, sort_keys=True))
            writer.write(topic, message, log_time)
    return target


@pytest.fixture(scope="module")
def recorded_attempt(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """One attempt recorded by the behaviour session (ball_01 pushed from the first approach)."""
    with first_trials(1):
        session = recorder.record_session(tmp_path_factory.mktemp("attempt") / "s", instances="ball_01",
                                          behaviours=True, seed=4)
    return session / "trial-00000.mcap"


@pytest.fixture(scope="module")
def behaviour_session(recorded_attempt: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A behaviour session of the viewed instances (and box_01, not viewed): every behaviour from every approach,
    one trial each, as the recorder orders them; the recorded attempt, and copies of it for the others."""
    config = recorder.make_config(instances=",".join(BEHAVING), behaviours=True)
    folder = tmp_path_factory.mktemp("behaviours") / "behaviours"
    for index in range(config.trials):
        instance, behaviour, approach = config.attempt(index)
        attempt_copy(recorded_attempt, folder / f"trial-{index:05d}.mcap", index, instance, behaviour,
                     recorder.APPROACHES_DEG.index(approach))
    return folder


@pytest.fixture(scope="module")
def table(session: Path, behaviour_session: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The table converted from the viewing session and its behaviour session."""
    out = tmp_path_factory.mktemp("hermans2011-table") / "features.parquet"
    assert cli.main(["convert", str(session), str(behaviour_session), "--protocol", "hermans2011",
                     "--out", str(out)]) == 0
    return out


def attempts_of(folder: Path) -> list[behaviours.Attempt]:
    """The attempts of a behaviour session, read back from the outcome their events carry."""
    found = []
    for trial in sorted(folder.glob("trial-*.mcap")):
        with open_bag(trial, None) as bag:
            last = json.loads(list(bag.messages([converter.TRIAL]))[-1][2].parameters_json)
        found.append(behaviours.Attempt(last["instance"], last["behaviour"], last["approach_deg"],
                                        last["outcome"]["success"], {}))
    return found


def pictures(trial: Path) -> list[np.ndarray]:
    with open_bag(trial, None) as bag:
        return [image_pixels(message) for _, _, message in bag.messages([converter.IMAGE])]


def test_each_picture_is_one_row_with_its_jpeg_lab_histogram_and_the_instance_labels(session: Path,
                                                                                    table: Path) -> None:
    converted = read_table(table)
    assert converted.protocol == "hermans2011" and len(converted) == len(INSTANCES) * VIEWS
    assert converted.table.schema.names == HERMANS2011_IMAGES.arrow_schema().names
    ids = converted.table.column("sample_id").to_pylist()
    assert ids == [f"hermans2011-s3/{t:05d}/{v:02d}" for t in range(len(INSTANCES)) for v in range(VIEWS)]
    rows = converted.table.to_pylist()
    recorded = [picture for trial in sorted(session.glob("trial-*.mcap")) for picture in pictures(trial)]
    for row, picture in zip(rows, recorded, strict=True):
        instance = objects.get(row["instance"])
        assert row["category"] == instance.category and row["view"] in (0, 1)
        assert row["category"] in learner.CATEGORIES  # the names the learner's per-category results use
        assert row["image"] == f"images/hermans2011-s3/{row['instance']}_v{row['view']:02d}.jpg"
        stored = row["image_jpeg"]
        assert stored.startswith(b"\xff\xd8\xff") and stored == converter.encode_jpeg(picture)  # JPEG SOI
        decoded = converter.decode_jpeg(stored)
        assert decoded.shape == picture.shape == (240, 384, 3)  # the recorded (quick) size
        assert np.sqrt(np.mean((decoded.astype(float) - picture) ** 2)) < 4  # q90: near the recorded frame
        assert np.array_equal(features.decode_picture(stored), decoded)  # what the learner's features start from
        truth = instance.attributes()
        assert all(row[name] == (bool(value) if name.startswith(("shape_", "colour_", "material_")) else value)
                   for name, value in truth.items())
        assert all(isinstance(row[name], bool) for name in converter.AFFORDANCE_LABELS)  # joined: see below
    lab = converted.view("colour")
    assert np.allclose(lab.sum(axis=1), 1.0)
    assert not np.allclose(lab[0], lab[VIEWS])  # a ball and a towel differ in colour


def test_the_colour_view_is_the_histogram_of_the_stored_picture_not_of_the_raw_frame(session: Path,
                                                                                    table: Path) -> None:
    converted = read_table(table)
    lab = converted.view("colour")
    recorded = [picture for trial in sorted(session.glob("trial-*.mcap")) for picture in pictures(trial)]
    for i, (stored, raw) in enumerate(zip(converted.table.column("image_jpeg").to_pylist(), recorded, strict=True)):
        assert np.array_equal(lab[i], converter.lab_histogram(converter.decode_jpeg(stored)))  # bit for bit
        assert np.abs(lab[i] - converter.lab_histogram(raw)).sum() > 0.01  # the raw frame's would differ


def test_the_same_frame_gives_the_same_jpeg_bytes(session: Path) -> None:
    frame = pictures(session / "trial-00000.mcap")[0]
    first = converter.encode_jpeg(frame)
    assert converter.encode_jpeg(frame.copy()) == first and converter.encode_jpeg(np.asfortranarray(frame)) == first


def test_the_split_vocabularies_come_from_the_table_pictures_of_the_training_rows(table: Path) -> None:
    converted = read_table(table)
    train = np.arange(VIEWS)  # the ball's pictures train; the towel's only use the words
    small = features.VisualVocabulary(n_textons=32, n_sift_words=64)
    views = features.split_views(converted, train, random_state=0, vocabulary=small)
    assert {view: matrix.shape for view, matrix in views.items()} == {
        "texton": (len(converted), 32), "colour": (len(converted), 432), "sift": (len(converted), 64)}
    for matrix in views.values():
        assert np.allclose(matrix.sum(axis=1), 1.0)


def test_a_second_conversion_takes_every_row_from_the_cache_and_writes_the_same_bytes(
        session: Path, behaviour_session: Path, table: Path, tmp_path: Path) -> None:
    before = read_table(table).table
    summary = converter.convert([session, behaviour_session], table)
    assert summary.ok and summary.cached == len(INSTANCES) + ATTEMPTS and summary.converted == 0
    assert summary.rows == len(INSTANCES) * VIEWS and f"wrote {summary.rows} rows" in str(summary)
    assert f"joined: attempts: {ATTEMPTS}" in str(summary)
    assert read_table(table).table.equals(before)  # the JPEG bytes too, through the cache's JSON
    again = tmp_path / "again.parquet"  # inputs in another order, converted afresh (two workers: the slow test)
    assert converter.convert([behaviour_session, session], again).converted == len(INSTANCES) + ATTEMPTS
    assert again.read_bytes() == table.read_bytes()  # (the provenance names the git revision: convert both now)


def rewrite(source: Path, target: Path, *, drop_picture: int | None = None, rename: dict[str, str] | None = None
            ) -> Path:
    """A copy of a trial MCAP without its ``drop_picture``-th picture, or with topics renamed."""
    target.parent.mkdir(parents=True, exist_ok=True)
    with open_bag(source, None) as bag, RecordingWriter(target, fsync=False) as writer:
        seen = -1
        for topic, log_time, message in bag.messages():
            if topic == converter.IMAGE:
                seen += 1
                if seen == drop_picture:
                    continue
            writer.write((rename or {}).get(topic, topic), message, log_time)
    return target


def test_a_trial_missing_a_picture_is_one_error_line(session: Path, tmp_path: Path,
                                                     capsys: pytest.CaptureFixture[str]) -> None:
    broken = rewrite(session / "trial-00000.mcap", tmp_path / "in" / "trial-00000.mcap", drop_picture=1)
    out = tmp_path / "t.parquet"
    assert cli.main(["convert", str(broken), "--protocol", "hermans2011", "--out", str(out)]) == 2
    error = [line for line in capsys.readouterr().err.splitlines() if not line.startswith("convert hermans2011: ")]
    assert len(error) == 1 and error[0].startswith("afford: error:"), error  # besides the progress line
    assert "view 1: no /camera/color/image_raw after its pre_capture event" in error[0]
    assert not out.exists()


def test_pictures_on_another_topic_are_one_error_line_naming_it(session: Path, tmp_path: Path,
                                                                capsys: pytest.CaptureFixture[str]) -> None:
    renamed = rewrite(session / "trial-00001.mcap", tmp_path / "in" / "trial-00001.mcap",
                      rename={converter.IMAGE: "/camera/rgb/image_raw"})
    out = tmp_path / "t.parquet"
    assert cli.main(["convert", str(renamed), "--protocol", "hermans2011", "--out", str(out)]) == 2
    error = capsys.readouterr().err.strip().splitlines()
    assert len(error) == 1 and "missing required topic /camera/color/image_raw" in error[0], error
    assert not out.exists()


# --- the join with the behaviour session ------------------------------------------------------------------


def test_the_recorded_attempt_carries_its_outcome_where_the_converter_reads_it(recorded_attempt: Path) -> None:
    with open_bag(recorded_attempt, None) as bag:
        events = [message for _, _, message in bag.messages([converter.TRIAL])]
        assert converter.requires(bag) == (converter.TRIAL,)  # no pictures needed in an attempt
    end = json.loads(events[-1].parameters_json)
    assert end["behaviour"] == "push" and end["instance"] == "ball_01"
    assert end["outcome"]["success"] is False and end["outcome"]["measures"]["kept"] is False  # it rolled away
    assert converter.BEHAVIOURS == behaviours.AFFORDANCES  # one mapping, stated on both sides


def test_every_picture_is_labelled_with_its_instance_affordances_by_the_papers_rule(table: Path,
                                                                                   behaviour_session: Path) -> None:
    converted = read_table(table)
    assert len(converted) == len(INSTANCES) * VIEWS  # the attempts are labels, not rows
    truth = behaviours.affordances(attempts_of(behaviour_session))
    for row in converted.table.to_pylist():
        assert {name: row[name] for name in converter.AFFORDANCE_LABELS} == truth[row["instance"]]
    labels = {row["instance"]: row for row in converted.table.to_pylist()}
    assert labels["ball_01"]["rollable"] and not labels["ball_01"]["traversable"]
    assert labels["towel_01"]["traversable"] and not labels["towel_01"]["rollable"]
    assert not labels["towel_01"]["graspable"] and labels["towel_01"]["liftable"]  # grasped from 2 of 3 only


def test_the_joined_table_records_both_sessions_and_the_unpictured_attempts(table: Path) -> None:
    meta = read_table(table).schema_meta
    sources = meta["provenance"]["sources"]
    assert {name.split("/")[0] for name in sources} == {"session", "behaviours"}
    assert len(sources) == len(INSTANCES) + ATTEMPTS
    assert meta["extra"]["joined"] == {"attempts": ATTEMPTS, "instances": 2, "unpictured_instances": 1,
                                       "unpictured": ["box_01"]}


def refused(inputs: list[Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> str:
    """The one error line of converting ``inputs`` (exit 2, no table written)."""
    out = tmp_path / "refused.parquet"
    assert cli.main(["convert", *map(str, inputs), "--protocol", "hermans2011", "--out", str(out)]) == 2
    error = [line for line in capsys.readouterr().err.splitlines() if not line.startswith("convert hermans2011: ")]
    assert len(error) == 1 and error[0].startswith("afford: error:"), error
    assert not out.exists()
    return error[0]


def subset(behaviour_session: Path, tmp_path: Path, keep: Callable[[tuple[str, str, float]], bool]) -> Path:
    """A behaviour session of the attempts of ``behaviour_session`` that ``keep`` keeps."""
    config = recorder.make_config(instances=",".join(BEHAVING), behaviours=True)
    folder = tmp_path / "some-behaviours"
    folder.mkdir(parents=True)
    for index in range(config.trials):
        if keep(config.attempt(index)):
            (folder / f"trial-{index:05d}.mcap").symlink_to(behaviour_session / f"trial-{index:05d}.mcap")
    return folder


def test_pictures_without_behaviour_attempts_or_attempts_without_pictures_are_refused(
        session: Path, behaviour_session: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert "no behaviour attempts to label the pictures with" in refused([session], tmp_path, capsys)
    assert "behaviour attempts but no pictures to label" in refused([behaviour_session], tmp_path, capsys)


def test_a_pictured_instance_without_attempts_is_refused(session: Path, behaviour_session: Path, tmp_path: Path,
                                                         capsys: pytest.CaptureFixture[str]) -> None:
    some = subset(behaviour_session, tmp_path, lambda attempt: attempt[0] != "towel_01")
    assert "no behaviour attempts of towel_01 among the inputs" in refused([session, some], tmp_path, capsys)


def test_an_instance_missing_a_behaviour_or_an_approach_is_refused(session: Path, behaviour_session: Path,
                                                                   tmp_path: Path,
                                                                   capsys: pytest.CaptureFixture[str]) -> None:
    no_traverse = subset(behaviour_session, tmp_path / "a", lambda a: a[:2] != ("towel_01", "traverse"))
    assert "towel_01's behaviour attempts lack traverse" in refused([session, no_traverse], tmp_path, capsys)
    one_lost = subset(behaviour_session, tmp_path / "b", lambda a: a != ("ball_01", "shove", 90.0))
    error = refused([session, one_lost], tmp_path, capsys)
    assert "ball_01's shove was tried from fewer approaches than its other behaviours (0°, 180° of 0°, 90°, 180°)" \
        in error


@pytest.mark.slow
def test_a_recorded_behaviour_session_labels_the_pictures_as_its_physics_decided(session: Path,
                                                                                  tmp_path: Path) -> None:
    """The whole chain on real attempts (42, a few minutes on 2 cores), converted on two workers: the
    converter's labels are the recorder's rule on the outcomes the physics gave, in the same bytes as on one."""
    tried = recorder.record_session(tmp_path / "behaviours", instances=",".join(INSTANCES), behaviours=True, seed=4)
    out, alone = tmp_path / "t.parquet", tmp_path / "alone.parquet"
    assert cli.main(["convert", str(session), str(tried), "--protocol", "hermans2011", "--out", str(out),
                     "--workers", "2"]) == 0
    assert converter.convert([session, tried], alone).ok and alone.read_bytes() == out.read_bytes()
    summaries = json.loads((tried / "session.json").read_text())["trials"]
    truth = behaviours.affordances(behaviours.Attempt(t["instance"], t["behaviour"], t["approach_deg"], t["success"],
                                                      t["measures"]) for t in summaries)
    rows = read_table(out).table.to_pylist()
    assert all({name: row[name] for name in converter.AFFORDANCE_LABELS} == truth[row["instance"]] for row in rows)
    assert truth["ball_01"]["rollable"] and not truth["ball_01"]["traversable"]
    assert truth["towel_01"]["traversable"] and not truth["towel_01"]["rollable"]


def test_behaviour_sessions_of_other_instances_with_the_same_seed_join(session: Path, behaviour_session: Path,
                                                                       table: Path, tmp_path: Path) -> None:
    balls = subset(behaviour_session, tmp_path / "a", lambda attempt: attempt[0] == "ball_01")
    towels = subset(behaviour_session, tmp_path / "b", lambda attempt: attempt[0] == "towel_01")
    out = tmp_path / "t.parquet"  # both sessions are hermans2011-s4: the attempts are named by what was tried
    assert converter.convert([session, balls, towels], out).ok
    assert read_table(out).table.equals(read_table(table).table)
