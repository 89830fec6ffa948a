"""I/O benchmarks, measured side by side in one run and printed as ratios (also bench/results/io.json).

* writer: :class:`RecordingWriter` on 640×480 RGB-D frames (rgb8 + 16UC1) at 30 Hz of log time against the
  bare ``mcap`` writer with the same compression and chunk size writing the same pre-serialised bytes
  (target ≥ 0.9);
* reader: :func:`open_bag` decoding every frame to numpy against bare ``mcap`` iteration of the same file
  (``make_reader(...).iter_messages()``; target ≥ 0.8);
* memory: peak RSS of a process reading a large recording against one reading a tenth of it (2 GB vs
  200 MB, ``--quick`` 1 GB vs 100 MB; target ≤ 1.2).

Usage: ``python bench/bench_io.py [--quick]``.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from mcap.reader import make_reader
from mcap.writer import Writer

from afford_data import messages as m
from afford_data.reader import open_bag
from afford_data.writer import COMPRESSIONS, DEFAULT_CHUNK_SIZE, RecordingWriter, offered_qos_profiles

T0 = 1_700_000_000_000_000_000
PERIOD_NS = 1_000_000_000 // 30
HEIGHT, WIDTH = 480, 640
COLOR, DEPTH = "/camera/color/image_raw", "/camera/depth/image_raw"
RESULTS = Path(__file__).parent / "results" / "io.json"
TARGETS = {"writer": 0.9, "reader": 0.8, "memory": 1.2}


def frames(count: int, seed: int = 0) -> list[tuple[np.ndarray, np.ndarray]]:
    """Sim-like RGB-D frames: a shaded table, a moving box, sensor noise (compressible like renders are)."""
    rng = np.random.default_rng(seed)
    rows, cols = np.mgrid[0:HEIGHT, 0:WIDTH]
    result = []
    for i in range(count):
        rgb = np.empty((HEIGHT, WIDTH, 3), np.uint8)
        rgb[..., 0] = (rows * 200 // HEIGHT).astype(np.uint8)
        rgb[..., 1] = (cols * 180 // WIDTH).astype(np.uint8)
        rgb[..., 2] = 90
        depth = (900 + rows * 600 // HEIGHT).astype(np.uint16)
        left = 100 + (i * 7) % 300
        rgb[200:320, left:left + 120] = (200, 40, 40)
        depth[200:320, left:left + 120] = 780
        rgb += rng.integers(0, 4, rgb.shape, dtype=np.uint8)
        depth += rng.integers(0, 3, depth.shape, dtype=np.uint16)
        result.append((rgb, depth))
    return result


def rgbd_messages(pool: list[tuple[np.ndarray, np.ndarray]], count: int) -> list[tuple[str, int, Any]]:
    """``count`` RGB-D frame pairs at 30 Hz, cycling through ``pool``."""
    items = []
    for i in range(count):
        rgb, depth = pool[i % len(pool)]
        t = T0 + i * PERIOD_NS
        items.append((COLOR, t, m.image_from_array(rgb, "rgb8", t, "camera_color_optical")))
        items.append((DEPTH, t, m.image_from_array(depth, "16UC1", t, "camera_color_optical")))
    return items


def write_ours(path: Path, items: list, compression: str) -> float:
    start = time.perf_counter()
    with RecordingWriter(path, compression=compression) as writer:  # type: ignore[arg-type]
        for topic, t, message in items:
            writer.write(topic, message, t)
    return time.perf_counter() - start


def write_bare(path: Path, serialised: list[tuple[str, int, bytes]], compression: str) -> float:
    start = time.perf_counter()
    with open(path, "wb") as stream:
        writer = Writer(stream, chunk_size=DEFAULT_CHUNK_SIZE, compression=COMPRESSIONS[compression])
        writer.start(profile="ros2", library="bench")
        schema = writer.register_schema("sensor_msgs/msg/Image", "ros2msg", m.msgdef("sensor_msgs/msg/Image").encode())
        channels = {topic: writer.register_channel(topic, "cdr", schema, {"offered_qos_profiles":
                                                                           offered_qos_profiles(topic)})
                    for topic in (COLOR, DEPTH)}
        for topic, t, data in serialised:
            writer.add_message(channels[topic], t, data, t)
        writer.finish()
    return time.perf_counter() - start


def side_by_side(ours: Callable[[], float], bare: Callable[[], float], rounds: int) -> dict[str, float]:
    """Run the two back to back ``rounds`` times; the median of the per-round ratios bare time / our time
    (higher is better; pairing the runs cancels most of the drift of a shared machine)."""
    ours_times, bare_times = [], []
    for i in range(rounds):
        if i % 2:
            ours_times.append(ours())
            bare_times.append(bare())
        else:
            bare_times.append(bare())
            ours_times.append(ours())
    ratios = [b / o for o, b in zip(ours_times, bare_times, strict=True)]
    return {"ours_s": round(statistics.median(ours_times), 4), "bare_s": round(statistics.median(bare_times), 4),
            "ratio": round(statistics.median(ratios), 3)}


def bench_writer(folder: Path, count: int, rounds: int) -> dict[str, Any]:
    items = rgbd_messages(frames(30), count)
    serialised = [(topic, t, m.serialize(message)) for topic, t, message in items]
    megabytes = sum(len(data) for _, _, data in serialised) / 1e6
    results: dict[str, Any] = {"frames": count, "raw_mb": round(megabytes, 1)}
    for compression in ("zstd", "lz4", "none"):
        ours, bare = folder / f"ours-{compression}.mcap", folder / f"bare-{compression}.mcap"
        result = side_by_side(lambda c=compression, p=ours: write_ours(p, items, c),
                              lambda c=compression, p=bare: write_bare(p, serialised, c), rounds)
        result["ours_mb_s"] = round(megabytes / result["ours_s"], 1)
        results[compression] = result
        ours.unlink()
        bare.unlink()
    results["ratio"] = results["zstd"]["ratio"]
    return results


def read_ours(path: Path) -> float:
    start = time.perf_counter()
    with open_bag(path) as bag:
        for _, _, message in bag.messages():
            m.array_from_image(message)
    return time.perf_counter() - start


def read_bare(path: Path, validate_crcs: bool = False) -> float:
    start = time.perf_counter()
    with open(path, "rb") as stream:
        for _ in make_reader(stream, validate_crcs=validate_crcs).iter_messages():
            pass
    return time.perf_counter() - start


def bench_reader(folder: Path, count: int, rounds: int) -> dict[str, Any]:
    items = rgbd_messages(frames(30), count)
    results: dict[str, Any] = {"frames": count}
    for compression in ("zstd", "lz4", "none"):
        path = folder / f"read-{compression}.mcap"
        write_ours(path, items, compression)
        results[compression] = side_by_side(lambda p=path: read_ours(p), lambda p=path: read_bare(p), rounds)
        checked = side_by_side(lambda p=path: read_ours(p), lambda p=path: read_bare(p, validate_crcs=True), rounds)
        results[compression]["ratio_vs_bare_with_crcs"] = checked["ratio"]
        path.unlink()
    results["ratio"] = results["zstd"]["ratio"]
    return results


# Peak RSS of the reading process alone: VmHWM is per address space, whereas ru_maxrss on Linux keeps the
# high-water mark of the forking parent across exec.
PEAK_SCRIPT = """
import resource, sys
from pathlib import Path
from afford_data import messages as m
from afford_data.reader import open_bag
with open_bag(sys.argv[1]) as bag:
    for _, _, message in bag.messages():
        m.array_from_image(message)
status = Path("/proc/self/status")
if status.exists():
    print(next(int(line.split()[1]) for line in status.read_text().splitlines() if line.startswith("VmHWM:")) * 1024)
else:
    print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)
"""


def peak_rss(path: Path) -> int:
    done = subprocess.run([sys.executable, "-c", PEAK_SCRIPT, str(path)], check=True, capture_output=True, text=True)
    return int(done.stdout.strip())


def write_sized(path: Path, megabytes: int) -> int:
    """A recording of about ``megabytes`` MB (no compression, so writing is quick); returns its frames."""
    pool = frames(30)
    frame_bytes = HEIGHT * WIDTH * 5
    count = max(1, megabytes * 1_000_000 // frame_bytes)
    with RecordingWriter(path, compression="none", fsync=False) as writer:
        for i in range(count):
            rgb, depth = pool[i % len(pool)]
            t = T0 + i * PERIOD_NS
            writer.write(COLOR, m.image_from_array(rgb, "rgb8", t, "cam"), t)
            writer.write(DEPTH, m.image_from_array(depth, "16UC1", t, "cam"), t)
    return count


def bench_memory(folder: Path, small_mb: int) -> dict[str, Any]:
    small, large = folder / "small.mcap", folder / "large.mcap"
    write_sized(small, small_mb)
    write_sized(large, small_mb * 10)
    small_rss, large_rss = peak_rss(small), peak_rss(large)
    result = {"small_mb": round(small.stat().st_size / 1e6), "large_mb": round(large.stat().st_size / 1e6),
              "small_peak_rss_mb": round(small_rss / 1e6, 1), "large_peak_rss_mb": round(large_rss / 1e6, 1),
              "ratio": round(large_rss / small_rss, 3)}
    small.unlink()
    large.unlink()
    return result


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="fewer frames and a 1 GB / 100 MB memory pair")
    args = parser.parse_args()
    count, rounds, small_mb = (90, 5, 100) if args.quick else (300, 7, 200)
    # Throughput runs in memory (tmpfs) where there is one, so the disk's speed (the same for both) does not
    # drown the writers' own cost; fsyncs still run. The memory pair goes to the ordinary temporary folder.
    memory_folder = Path("/dev/shm") if Path("/dev/shm").is_dir() else None
    with tempfile.TemporaryDirectory(prefix="bench-io-", dir=memory_folder) as fast, \
            tempfile.TemporaryDirectory(prefix="bench-io-") as disk:
        results = {"quick": args.quick, "throughput_folder": str(Path(fast).parent),
                   "load_average_before": round(os.getloadavg()[0], 2),
                   "writer": bench_writer(Path(fast), count, rounds),
                   "reader": bench_reader(Path(fast), count, rounds), "memory": bench_memory(Path(disk), small_mb)}
    for name in ("writer", "reader"):
        for compression in ("zstd", "lz4", "none"):
            r = results[name][compression]
            extra = f"  (vs bare with CRC checks {r['ratio_vs_bare_with_crcs']:.3f})" if name == "reader" else ""
            print(f"{name:6s} {compression:4s}  ours {r['ours_s']:.3f} s  bare mcap {r['bare_s']:.3f} s  "
                  f"ratio {r['ratio']:.3f}{extra}")
    memory = results["memory"]
    print(f"memory  {memory['large_mb']} MB → {memory['large_peak_rss_mb']} MB peak RSS, "
          f"{memory['small_mb']} MB → {memory['small_peak_rss_mb']} MB; ratio {memory['ratio']:.3f}")
    verdicts = {
        "writer": results["writer"]["ratio"] >= TARGETS["writer"],
        "reader": results["reader"]["ratio"] >= TARGETS["reader"],
        "memory": memory["ratio"] <= TARGETS["memory"],
    }
    results["load_average_after"] = round(os.getloadavg()[0], 2)
    print(f"load average {results['load_average_before']} before, {results['load_average_after']} after "
          f"({os.cpu_count()} CPUs); ratios are medians of paired runs")
    results["targets"] = TARGETS
    results["met"] = verdicts
    for name, ok in verdicts.items():
        print(f"{name:6s} ratio {results[name]['ratio']:.3f} (target {'≥' if name != 'memory' else '≤'} "
              f"{TARGETS[name]}): {'met' if ok else 'MISSED'}")
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(json.dumps(results, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
