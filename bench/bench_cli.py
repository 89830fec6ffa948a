"""How fast the CLI answers: ``afford info TRIAL.mcap`` and ``afford --help`` against the imports any bag
reader must pay for (``python -c "import mcap.reader, rosbags.highlevel"``), in one run, alternated.

Each command runs in a fresh interpreter, ``ROUNDS`` times in turn (baseline, info, help, baseline, ...);
the best and the median wall time of each are printed with their ratio to the baseline's (target: at most
2×). TRIAL.mcap is a synthetic 3 s trial (RGB-D frames, camera info, joint states, poses) written with the
project's writer, or the recording given as the first argument. Run: ``python bench/bench_cli.py [TRIAL]``.
"""

from __future__ import annotations

import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from afford_data import messages as m
from afford_data.writer import RecordingWriter

ROUNDS = 7
FRAME_NS = 33_333_333


def synthetic_trial(path: Path, frames: int = 90, height: int = 48, width: int = 64) -> Path:
    """A recording shaped like a quick trial: 30 Hz RGB-D, camera info, joint states, end-effector pose."""
    rng = np.random.default_rng(0)
    t0 = 1_700_000_000_000_000_000
    with RecordingWriter(path) as writer:
        for i in range(frames):
            t = t0 + i * FRAME_NS
            writer.write("/camera/color/image_raw", m.image_from_array(
                rng.integers(0, 256, (height, width, 3), dtype=np.uint8), "rgb8", t, "camera"), t)
            writer.write("/camera/depth/image_raw", m.image_from_array(
                rng.integers(300, 2000, (height, width), dtype=np.uint16), "16UC1", t, "camera"), t)
            writer.write("/camera/color/camera_info",
                         m.camera_info(t, "camera", width, height, 50.0, 50.0, width / 2, height / 2), t)
            writer.write("/joint_states", m.joint_state(t, ["j1", "j2"], rng.normal(size=2)), t)
            writer.write("/arm/ee_pose", m.pose_stamped(t, "world", rng.normal(size=3), (1.0, 0.0, 0.0, 0.0)), t)
    return path


def wall_seconds(command: list[str]) -> float:
    start = time.perf_counter()
    subprocess.run(command, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - start


def main() -> None:
    with tempfile.TemporaryDirectory() as scratch:
        trial = Path(sys.argv[1]) if len(sys.argv) > 1 else synthetic_trial(Path(scratch) / "trial-00000.mcap")
        commands = {
            "import mcap.reader, rosbags.highlevel": [sys.executable, "-c", "import mcap.reader, rosbags.highlevel"],
            "afford info TRIAL.mcap": [sys.executable, "-m", "afford_data.cli", "info", str(trial)],
            "afford --help": [sys.executable, "-m", "afford_data.cli", "--help"],
        }
        for command in commands.values():  # warm the file cache and the bytecode
            wall_seconds(command)
        times: dict[str, list[float]] = {name: [] for name in commands}
        for _ in range(ROUNDS):
            for name, command in commands.items():
                times[name].append(wall_seconds(command))
    baseline = next(iter(times.values()))
    print(f"{ROUNDS} alternated rounds, fresh interpreter each; ratio to the baseline's best (median)")
    for name, values in times.items():
        best, median = min(values), statistics.median(values)
        print(f"  {name:<40} best {best:6.3f} s  median {median:6.3f} s  "
              f"ratio {best / min(baseline):4.2f}× ({median / statistics.median(baseline):4.2f}×)")


if __name__ == "__main__":
    main()
