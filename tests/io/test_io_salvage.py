"""Fault injection: cuts, flipped bits, a missing summary and a killed writer, against an oracle built with
the ``mcap`` package alone. The reader only ever raises InputError, and recover keeps every sound chunk."""

from __future__ import annotations

import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
from iohelpers import as_written, chunk_messages, flip_bit, read_all, trial_messages, write_recording
from mcap.reader import make_reader

from afford_data import messages as m
from afford_data import salvage
from afford_data.errors import InputError
from afford_data.reader import Bag, open_bag
from afford_data.recover import recover
from afford_data.writer import part_path

CUTS = 60


@pytest.fixture(scope="module")
def recording(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("salvage")
    return write_recording(folder / "trial.mcap", trial_messages(frames=30), chunk_size=2048)


@pytest.fixture(scope="module")
def chunks(recording: Path) -> list:
    return chunk_messages(recording)


def expected_before(chunks: list, cut: int) -> list:
    """The messages of every chunk that lies entirely before byte ``cut``, in log-time order."""
    kept = [message for _, end, messages in chunks if end <= cut for message in messages]
    return sorted(kept, key=lambda message: message[1])


def assert_sound(path: Path) -> None:
    """``path`` is a finished MCAP: summary, statistics, every CRC valid."""
    with open(path, "rb") as stream:
        reader = make_reader(stream, validate_crcs=True)
        assert reader.get_summary() is not None and reader.get_summary().statistics is not None
        for _ in reader.iter_messages():
            pass
    with open_bag(path) as bag:
        assert bag.report.complete, bag.report


def test_cut_at_random_offsets(recording: Path, chunks: list, tmp_path: Path) -> None:
    data = recording.read_bytes()
    rng = np.random.default_rng(2024)
    boundaries = [end for _, end, _ in chunks] + [start for start, _, _ in chunks]
    cuts = sorted({*rng.integers(1, len(data), CUTS).tolist(), *range(1, 10), *boundaries, len(data) - 1})
    assert len(cuts) >= 50
    for cut in cuts:
        damaged = tmp_path / f"cut-{cut}.mcap"
        damaged.write_bytes(data[:cut])
        if cut < len(salvage.MAGIC):
            with pytest.raises(InputError, match="cut inside the MCAP magic"):
                open_bag(damaged)
            continue
        expected = expected_before(chunks, cut)
        with open_bag(damaged) as bag:
            got = _raw(bag)
            assert not bag.report.complete
        assert got == expected, f"cut at {cut}"
        report = recover(damaged, tmp_path / f"recovered-{cut}.mcap")
        assert report.messages == len(expected)
        assert_sound(report.dest)
        assert read_all(report.dest) == expected
        damaged.unlink()
        report.dest.unlink()


def _raw(bag: Bag) -> list:
    return [(topic, t, m.serialize(message)) for topic, t, message in bag.messages()]


def chunk_infos(path: Path) -> list[salvage.ChunkInfo]:
    return salvage.scan(path).chunks


@pytest.mark.parametrize("compression", ["zstd", "none"])
def test_flipped_bit_in_a_chunk_skips_only_that_chunk(tmp_path: Path, compression: str) -> None:
    good = write_recording(tmp_path / "good.mcap", trial_messages(frames=30), chunk_size=2048,
                           compression=compression)
    chunks = chunk_messages(good)
    infos = chunk_infos(good)
    rng = np.random.default_rng(7)
    for victim in rng.choice(np.arange(1, len(infos)), 4, replace=False):  # chunk 0 holds channel records
        info = infos[victim]
        damaged = tmp_path / f"flip-{victim}.mcap"
        damaged.write_bytes(good.read_bytes())
        flip_bit(damaged, int(rng.integers(info.data_offset + 16, info.data_offset + info.data_length)),
                 int(rng.integers(0, 8)))
        expected = sorted((m for i, (_, _, ms) in enumerate(chunks) if i != victim for m in ms), key=lambda m: m[1])
        with open_bag(damaged) as bag:
            got = _raw(bag)
            report = bag.report
        assert got == expected
        assert (report.complete, report.skipped_chunks) == (False, 1)
        assert report.skipped_bytes == info.end - info.offset
        assert f"chunk at byte {info.offset}" in report.reason
        recovered = recover(damaged, tmp_path / f"recovered-{victim}.mcap")
        assert recovered.skipped_chunks == 1
        assert_sound(recovered.dest)
        assert read_all(recovered.dest) == expected


def test_flipped_chunk_length_resynchronises(recording: Path, chunks: list, tmp_path: Path) -> None:
    infos = chunk_infos(recording)
    victim = len(infos) // 2
    for keep_summary in (True, False):
        damaged = tmp_path / f"length-{keep_summary}.mcap"
        data = recording.read_bytes()
        if not keep_summary:
            data = data[: salvage.scan(recording).data_end_offset]
        damaged.write_bytes(data)
        flip_bit(damaged, infos[victim].offset + 6, 3)  # a high byte of the record length
        expected = sorted((m for i, (_, _, ms) in enumerate(chunks) if i != victim for m in ms), key=lambda m: m[1])
        with open_bag(damaged) as bag:
            assert _raw(bag) == expected
            assert not bag.report.complete


def test_no_summary_or_footer(recording: Path, chunks: list, tmp_path: Path) -> None:
    scan = salvage.scan(recording)
    assert scan.data_end_offset is not None
    damaged = tmp_path / "nosummary.mcap"
    damaged.write_bytes(recording.read_bytes()[: scan.data_end_offset])
    everything = expected_before(chunks, len(recording.read_bytes()))
    with open_bag(damaged) as bag:
        assert _raw(bag) == everything
        assert "no data end record" in bag.report.reason
        assert sum(bag.message_counts.values()) == len(everything)


def test_flipped_bit_in_the_summary(recording: Path, chunks: list, tmp_path: Path) -> None:
    scan = salvage.scan(recording)
    damaged = tmp_path / "summary.mcap"
    damaged.write_bytes(recording.read_bytes())
    flip_bit(damaged, scan.data_end_offset + 40, 1)
    with open_bag(damaged) as bag:
        assert _raw(bag) == expected_before(chunks, scan.size)
        assert "summary CRC mismatch" in bag.report.reason


def test_random_bit_flips_anywhere(recording: Path, chunks: list, tmp_path: Path) -> None:
    data = recording.read_bytes()
    rng = np.random.default_rng(99)
    for offset in rng.integers(len(salvage.MAGIC), len(data) - len(salvage.MAGIC), 50).tolist():
        damaged = tmp_path / "flip.mcap"
        damaged.write_bytes(data)
        flip_bit(damaged, offset, int(rng.integers(0, 8)))
        untouched = sorted((m for start, end, ms in chunks if not start <= offset < end for m in ms),
                           key=lambda m: m[1])
        with open_bag(damaged) as bag:
            got = _raw(bag)
        assert set(untouched) <= set(got), f"flip at {offset}"
        assert [t for _, t, _ in got] == sorted(t for _, t, _ in got)
        assert_sound(recover(damaged, tmp_path / "recovered.mcap", force=True).dest)


KILL_SCRIPT = textwrap.dedent("""
    import sys, time
    from pathlib import Path
    sys.path.insert(0, sys.argv[2])
    from iohelpers import trial_messages
    from afford_data.writer import RecordingWriter
    out = Path(sys.argv[1])
    for trial in range(3):
        with RecordingWriter(out / f"trial-{trial:05d}.mcap", compression="lz4") as writer:
            for topic, t, message in trial_messages(frames=300 if trial == 2 else 20, seed=trial):
                writer.write(topic, message, t)
                if trial == 2:
                    print(t, flush=True)
                    time.sleep(0.001)
""")


def test_sigkill_mid_trial_leaves_earlier_trials_and_a_recoverable_part(tmp_path: Path) -> None:
    process = subprocess.Popen([sys.executable, "-c", KILL_SCRIPT, str(tmp_path), str(Path(__file__).parent)],
                               stdout=subprocess.PIPE, text=True)
    assert process.stdout is not None
    printed = [int(process.stdout.readline()) for _ in range(600)]  # 120 frames, 4 s of log time
    process.kill()
    process.wait(timeout=30)
    for trial in range(2):
        path = tmp_path / f"trial-{trial:05d}.mcap"
        assert read_all(path) == as_written(trial_messages(frames=20, seed=trial))
    part = part_path(tmp_path / "trial-00002.mcap")
    assert part.exists() and not (tmp_path / "trial-00002.mcap").exists()
    report = recover(part, tmp_path / "salvaged.mcap")
    assert not report.source_report.complete
    assert_sound(report.dest)
    salvaged = set(read_all(report.dest))
    flushed_by = printed[-1] - 1_000_000_000
    must_have = {item for item in as_written(trial_messages(frames=300, seed=2)) if item[1] <= flushed_by}
    assert must_have <= salvaged
    assert len(must_have) > 400
