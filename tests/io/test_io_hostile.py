"""Hostile MCAP files through the real CLI: decompression bombs and an impossible size claim are one damaged
chunk read in bounded memory, ``info`` does not call a file with a damaged chunk complete, and ``recover``
neither overwrites an existing file nor leaves a ``.part`` behind."""

from __future__ import annotations

import json
import resource
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
import zstandard
from iohelpers import (
    chunk_messages,
    flip_bit,
    lz4_bomb,
    read_all,
    trial_messages,
    write_recording,
    write_ros1,
    write_with_bomb,
    zstd_bomb,
)
from mcap.writer import Writer

from afford_data import cli, salvage
from afford_data import messages as m
from afford_data.errors import InputError
from afford_data.inspect import check_recording, describe_bag
from afford_data.reader import open_bag

BOMB = 1 << 30
VICTIM = 1  # the bomb replaces the second chunk (the first holds the channel records)
MEMORY_MARGIN_MB = 100
"""How far above the honest file's peak RSS the bombs may take the reading process (each inflates to 1 GiB)."""


READS = textwrap.dedent("""
    import contextlib, io, json, sys
    from pathlib import Path
    from afford_data.cli import main

    def peak_mb():  # VmHWM: this address space's own; ru_maxrss would count the forking parent's too
        status = Path("/proc/self/status").read_text().splitlines()
        return next(int(line.split()[1]) for line in status if line.startswith("VmHWM:")) // 1024

    def afford(*args):
        out, err = io.StringIO(), io.StringIO()
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            code = main(list(args))
        return [code, out.getvalue(), err.getvalue()]

    results = {}
    for name, path, dest in json.loads(sys.argv[1]):
        results[name] = {"info": afford("info", path), "doctor": afford("doctor", path),
                         "recover": afford("recover", path, dest),
                         "peak_mb": peak_mb()}
    print(json.dumps(results))
""")
"""Runs ``afford info``, ``doctor`` and ``recover`` on each file in turn in one process, noting the process's
peak RSS after each file (the honest file first: its peak is the baseline)."""


@pytest.fixture(scope="module")
def corpus(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """The honest recording and its hostile twins, each with chunk ``VICTIM`` replaced."""
    folder = tmp_path_factory.mktemp("hostile")
    items = trial_messages(frames=8)
    zstd_body, lz4_body = zstd_bomb(BOMB), lz4_bomb(BOMB)
    no_content_size = zstandard.ZstdCompressor(write_content_size=False).compress(bytes(4096))
    cases = {
        "zstd-bomb": ("zstd", zstd_body, BOMB),
        "zstd-bomb-claiming-100-bytes": ("zstd", zstd_body, 100),
        "lz4-bomb": ("lz4", lz4_body, BOMB),
        "lz4-bomb-claiming-100-bytes": ("lz4", lz4_body, 100),
        "claims-2^40-bytes": ("zstd", no_content_size, 1 << 40),
    }
    files = {"honest": write_recording(folder / "honest.mcap", items, chunk_size=2048)}
    for name, (compression, body, claim) in cases.items():
        files[name] = write_with_bomb(folder / f"{name}.mcap", items, VICTIM, body, claim, compression=compression,
                                      chunk_size=2048)
    return files


@pytest.fixture(scope="module")
def intact(corpus: dict[str, Path]) -> list:
    """The messages of every chunk but the victim, in log-time order."""
    chunks = chunk_messages(corpus["honest"])
    return sorted((m for i, (_, _, ms) in enumerate(chunks) if i != VICTIM for m in ms), key=lambda m: m[1])


@pytest.fixture(scope="module")
def reads(corpus: dict[str, Path], tmp_path_factory: pytest.TempPathFactory) -> dict[str, dict]:
    """What info, doctor and recover said of each file of the corpus, and the peak RSS after each."""
    out = tmp_path_factory.mktemp("recovered")
    plan = [(name, str(path), str(out / f"{name}.mcap")) for name, path in corpus.items()]
    result = subprocess.run([sys.executable, "-c", READS, json.dumps(plan)], capture_output=True, text=True,
                            check=True)
    return json.loads(result.stdout)


@pytest.mark.parametrize("case", ["zstd-bomb", "zstd-bomb-claiming-100-bytes", "lz4-bomb",
                                  "lz4-bomb-claiming-100-bytes", "claims-2^40-bytes"])
def test_a_bomb_is_one_damaged_chunk_read_in_bounded_memory(case: str, corpus: dict[str, Path], intact: list,
                                                            reads: dict[str, dict], tmp_path: Path) -> None:
    honest, read = reads["honest"], reads[case]
    assert [honest[verb][0] for verb in ("info", "doctor", "recover")] == [0, 0, 0]
    where = f"chunk at byte {salvage.scan(corpus[case]).chunks[VICTIM].offset}"

    code, out, err = read["info"]
    assert (code, err.count("\n"), "complete: False" in out) == (1, 1, True), (out, err)
    assert "skipped_chunks: 1" in out and where in out, out

    code, out, err = read["doctor"]
    assert code == 1 and not err and "FAIL  readable: skipped 1 chunks" in out and where in out, (out, err)

    code, out, err = read["recover"]
    assert (code, err) == (0, ""), err
    assert f"recovered {len(intact)} messages" in out and "skipped 1 chunks" in out, out
    assert read_all(Path(out.split(" into ")[1].split(";")[0])) == intact
    assert read["peak_mb"] < honest["peak_mb"] + MEMORY_MARGIN_MB, (read["peak_mb"], honest["peak_mb"])


def test_the_chunk_limit_is_configurable(corpus: dict[str, Path], monkeypatch: pytest.MonkeyPatch) -> None:
    sizes = [chunk.uncompressed_size for chunk in salvage.scan(corpus["honest"]).chunks]
    monkeypatch.setenv(salvage.MAX_CHUNK_BYTES_ENV, str(max(sizes) - 1))
    with open_bag(corpus["honest"]) as bag:
        bag.verify()
        report = bag.report
    assert report.skipped_chunks == sizes.count(max(sizes))
    assert f"over the limit of {max(sizes) - 1} (set AFFORD_MAX_CHUNK_BYTES" in report.reason
    monkeypatch.setenv(salvage.MAX_CHUNK_BYTES_ENV, "lots")
    with pytest.raises(InputError, match="AFFORD_MAX_CHUNK_BYTES must be a positive number of bytes"):
        read_all(corpus["honest"])


def test_info_checks_chunk_crcs(corpus: dict[str, Path], tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    flipped = tmp_path / "flipped.mcap"
    flipped.write_bytes(corpus["honest"].read_bytes())
    victim = salvage.scan(flipped).chunks[3]
    flip_bit(flipped, victim.data_offset + victim.data_length // 2, 2)
    assert cli.main(["info", str(flipped)]) == 1
    out, err = capsys.readouterr()
    assert "complete: False" in out and "complete: True" not in out and f"chunk at byte {victim.offset}" in out
    assert err.startswith("afford: error:") and err.count("\n") == 1
    assert describe_bag(flipped)["damage"]["skipped_chunks"] == 1
    assert describe_bag(corpus["honest"])["complete"] is True


def test_info_does_not_claim_what_it_did_not_check(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    assert cli.main(["info", str(write_ros1(tmp_path / "trial.bag", trial_messages(frames=2)))]) == 0
    assert "complete: not verified; run afford doctor" in capsys.readouterr().out


def test_recover_refuses_an_existing_destination_unless_forced(corpus: dict[str, Path], tmp_path: Path,
                                                               capsys: pytest.CaptureFixture) -> None:
    dest = tmp_path / "out.mcap"
    dest.write_bytes(b"keep me")
    assert cli.main(["recover", str(corpus["zstd-bomb"]), str(dest)]) == 2
    out, err = capsys.readouterr()
    assert (out, err.count("\n")) == ("", 1) and "exists; pass --force" in err, err
    assert dest.read_bytes() == b"keep me" and sorted(p.name for p in tmp_path.iterdir()) == ["out.mcap"]
    assert cli.main(["recover", str(corpus["zstd-bomb"]), str(dest), "--force"]) == 0
    assert read_all(dest) and sorted(p.name for p in tmp_path.iterdir()) == ["out.mcap"]


@pytest.fixture()
def small_file_limit():
    """While active, writes past 64 kB fail with EFBIG (SIGXFSZ ignored) — a disk that fills up."""
    limits = resource.getrlimit(resource.RLIMIT_FSIZE)
    handler = signal.signal(signal.SIGXFSZ, signal.SIG_IGN)

    def apply() -> None:
        resource.setrlimit(resource.RLIMIT_FSIZE, (64 << 10, limits[1]))

    try:
        yield apply
    finally:
        resource.setrlimit(resource.RLIMIT_FSIZE, limits)
        signal.signal(signal.SIGXFSZ, handler)


def test_a_failed_recover_leaves_nothing_behind(tmp_path: Path, small_file_limit,
                                                capsys: pytest.CaptureFixture) -> None:
    source = write_recording(tmp_path / "big.mcap", trial_messages(frames=40, height=48, width=64), chunk_size=4096)
    assert source.stat().st_size > 4 * (64 << 10)
    out = tmp_path / "out"
    out.mkdir()
    small_file_limit()
    assert cli.main(["recover", str(source), str(out / "recovered.mcap")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("afford: error:") and err.count("\n") == 1, err
    assert list(out.iterdir()) == []


def test_losses_name_the_topics_and_span_of_what_damage_took(corpus: dict[str, Path], tmp_path: Path) -> None:
    honest = corpus["honest"]
    chunks = chunk_messages(honest)
    infos = salvage.scan(honest).chunks
    topics = sorted({topic for _, _, messages in chunks for topic, _, _ in messages})
    flipped = tmp_path / "flipped.mcap"
    flipped.write_bytes(honest.read_bytes())
    flip_bit(flipped, infos[3].data_offset + infos[3].data_length // 2, 2)
    with open_bag(flipped) as bag:
        assert bag.losses(topics, infos[4].start_ns + 1) == []
        lost = bag.losses(topics)  # verifies the chunks not read yet
        assert lost == [f"{', '.join(sorted({t for t, _, _ in chunks[3][2]}))}: chunk at byte {infos[3].offset}: "
                        "chunk CRC mismatch"]
        assert bag.losses(["/tf_static"]) == []
    cut = tmp_path / "cut.mcap"  # no summary: what the cut took is anything after the last sound chunk
    cut.write_bytes(honest.read_bytes()[: infos[5].data_offset + 10])
    with open_bag(cut) as bag:
        assert bag.losses(topics, None, infos[4].end_ns) == []
        lost = bag.losses(topics, infos[4].end_ns)
        assert len(lost) == 1 and lost[0].startswith(f"{', '.join(topics)}: chunk record at byte {infos[5].offset}")


def test_an_undecodable_message_is_skipped_and_counted(tmp_path: Path) -> None:
    items = trial_messages(frames=6)
    bad = next(i for i, (topic, _, _) in enumerate(items) if topic == "/joint_states")
    path = tmp_path / "one-bad.mcap"
    with open(path, "wb") as stream:
        writer = Writer(stream)
        writer.start("ros2", "test")
        schemas: dict[str, int] = {}
        channels: dict[str, int] = {}
        for i, (topic, t, message) in enumerate(items):
            name = message.__msgtype__
            schemas.setdefault(name, writer.register_schema(name, "ros2msg", m.msgdef(name).encode()))
            channels.setdefault(topic, writer.register_channel(topic, "cdr", schemas[name]))
            data = m.serialize(message)
            writer.add_message(channels[topic], t, data[:9] if i == bad else data, t)
        writer.finish()
    with open_bag(path) as bag:
        got = sorted((topic, t) for topic, t, _ in bag.messages())
        assert got == sorted((topic, t) for i, (topic, t, _) in enumerate(items) if i != bad)
        assert bag.report.undecoded["/joint_states"][0] == 1 and bag.report.complete
        lost = bag.losses(["/joint_states", "/tf_static"])
        assert len(lost) == 1 and lost[0].startswith("/joint_states: 1 message does not decode (first: at "), lost
        assert bag.losses(["/tf_static"]) == []
    failed = {check.name: check.detail for check in check_recording(path) if not check.ok}
    assert "/joint_states: 1 message does not decode" in failed["messages decode"], failed
