"""The recorder's writing thread: bounded, in order, drained on close and on signals, and the file's bytes
the same as writing on the recording thread."""

from __future__ import annotations

import signal
import subprocess
import sys
import textwrap
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from afford_data import messages as m
from afford_data.reader import open_bag
from afford_data.write_queue import WriteQueue
from afford_data.writer import RecordingWriter, part_path

T0 = 1_700_000_000_000_000_000
FRAME_NS = 33_333_333


def frames(count: int, height: int = 48, width: int = 64) -> list[tuple[str, int, object]]:
    """``(topic, log time, message)`` of ``count`` video frames with a mask and a joint state each."""
    rng = np.random.default_rng(1)
    items = []
    for i in range(count):
        t = T0 + i * FRAME_NS
        rgb = rng.integers(0, 256, (height, width, 3), dtype=np.uint8)
        mask = (rgb[..., 0] > 128).astype(np.uint8) * 255
        items += [("/camera/color/image_raw", t, m.image_from_array(rgb, "rgb8", t, "cam")),
                  ("/groundtruth/camera/color/mask", t, m.image_from_array(mask, "mono8", t, "cam")),
                  ("/joint_states", t, m.joint_state(t, ["j"], [float(i)]))]
    return items


def write(path: Path, items: list[tuple[str, int, object]], **options: object) -> Path:
    with RecordingWriter(path, fsync=False, **options) as writer:  # type: ignore[arg-type]
        for topic, t, message in items:
            writer.write(topic, message, t)
    return path


def test_the_queue_holds_at_most_its_size_and_handles_items_in_order() -> None:
    release, handled = threading.Event(), []

    def handle(item: int) -> None:
        release.wait()
        handled.append(item)

    queue = WriteQueue(handle, 3)
    for item in range(4):  # one being handled, three waiting
        queue.put(item)
    blocked = threading.Thread(target=queue.put, args=(4,), daemon=True)
    blocked.start()
    time.sleep(0.2)
    assert blocked.is_alive(), "a full queue must make the producer wait"
    assert queue.waiting == 4
    release.set()
    blocked.join(timeout=10)
    queue.drain()
    assert handled == [0, 1, 2, 3, 4] and queue.waiting == 0
    assert queue.close() is None


def test_an_error_on_the_thread_reaches_the_producer_and_later_items_are_dropped() -> None:
    handled = []

    def handle(item: int) -> None:
        if item == 1:
            raise ValueError("bad item")
        handled.append(item)

    queue = WriteQueue(handle, 2)
    queue.put(0)
    queue.put(1)
    with pytest.raises(ValueError, match="bad item"):
        queue.drain()
    with pytest.raises(ValueError, match="bad item"):
        queue.put(2)
    assert isinstance(queue.close(), ValueError) and handled == [0]


def test_queued_writing_gives_the_same_bytes(tmp_path: Path) -> None:
    items = frames(40)
    direct = write(tmp_path / "direct.mcap", items)
    queued = write(tmp_path / "queued.mcap", items, queue_size=4)
    assert queued.read_bytes() == direct.read_bytes()


def test_close_drains_the_queue_and_flush_pushes_it_to_the_file(tmp_path: Path) -> None:
    items = frames(30)
    path = tmp_path / "trial.mcap"
    with RecordingWriter(path, fsync=False, queue_size=2) as writer:
        for topic, t, message in items[:9]:
            writer.write(topic, message, t)
        writer.flush()
        with open_bag(part_path(path)) as bag:  # what a crash right now would leave
            assert sum(bag.message_counts.values()) == 9
        for topic, t, message in items[9:]:
            writer.write(topic, message, t)
    with open_bag(path) as bag:
        assert sum(bag.message_counts.values()) == len(items)


def test_a_message_the_thread_cannot_write_keeps_the_file_a_part(tmp_path: Path) -> None:
    path = tmp_path / "trial.mcap"
    with pytest.raises(ValueError, match="cannot serialise"), \
            RecordingWriter(path, fsync=False, queue_size=2) as writer:
        writer.write("/joint_states", m.joint_state(T0, ["j"], [0.0]), T0)
        writer.write("/bad", m.header(T0, "f"), T0 + 1, "sensor_msgs/msg/JointState")
        for i in range(10):
            writer.write("/joint_states", m.joint_state(T0 + 2 + i, ["j"], [0.0]), T0 + 2 + i)
    assert not path.exists()
    with open_bag(part_path(path)) as bag:
        assert bag.report.complete and sum(bag.message_counts.values()) == 1


QUEUED_SIGNAL_SCRIPT = textwrap.dedent("""
    import os, signal, sys
    import numpy as np
    from afford_data import messages as m
    from afford_data.writer import RecordingWriter, finish_on_signals
    frame = np.zeros((480, 640, 3), np.uint8)
    with RecordingWriter(sys.argv[1], queue_size=8) as writer, finish_on_signals(writer):
        for i in range(1000):
            t = 1_700_000_000_000_000_000 + i * 33_333_333
            writer.write("/camera/color/image_raw", m.image_from_array(frame, "rgb8", t, "cam"), t)
            if i == 60:
                os.kill(os.getpid(), signal.SIGTERM)
    print("not reached")
""")


def test_a_signal_drains_the_queue_into_the_finished_part(tmp_path: Path) -> None:
    """Every frame handed to the writer before SIGTERM is in the .part file, which is sound."""
    path = tmp_path / "trial.mcap"
    done = subprocess.run([sys.executable, "-c", QUEUED_SIGNAL_SCRIPT, str(path)], capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 128 + signal.SIGTERM, done.stderr
    assert "not reached" not in done.stdout and not path.exists()
    with open_bag(part_path(path)) as bag:
        assert bag.report.complete, bag.report
        assert bag.message_counts == {"/camera/color/image_raw": 61}
