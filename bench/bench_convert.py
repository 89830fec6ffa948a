"""ridge2009 conversion benchmarks, measured side by side in one run and printed as ratios (also
bench/results/convert.json).

* throughput: trials/s converting the same 160-trial session with 2 workers against 1, run back to back
  twice in the order 2, 1, 1, 2 (so a drift in the machine's speed hits both alike), the faster of each
  pair counted (as ``timeit`` does: the slower run measured something else too); each run's rate includes
  starting its workers, so the session must be long; target ≥ 1.7;
* tracker: frames/s of decoding the front camera's frames and tracking the object in them, against
  decoding the same frames alone (reported; the tracker must stay well above the 15–30 Hz video rate);
* memory: peak RSS converting a 160-trial session against a 16-trial one (target ≤ 1.2).

Recording 160 trials in the simulator takes long, so the bench records one quick session (eight trials)
and builds the large sessions by copying its trial files under new names, each copy's ``/afford/trial``
events rewritten to a trial index of its own (so every copy is a distinct trial with its own row).
Each conversion runs in a fresh process, its peak RSS read from ``/proc/self/status``.

The machine's scheduler shares CPU time between login sessions, not processes (autogroups): while others
keep a shared machine busy, two workers get no more CPU than one, so the throughput ratio only means
something on an otherwise idle machine; the load average is printed and stored beside it.

Usage: ``python bench/bench_convert.py [--quick] [--session DIR]`` (``--session``: reuse a quick session;
``--quick``: 80 trials for the throughput pair instead of 160).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from mcap.reader import make_reader
from mcap.writer import CompressionType, Writer

from afford_data import messages

RESULTS = Path(__file__).parent / "results" / "convert.json"
TARGETS = {"throughput": 1.7, "memory": 1.2}
THROUGHPUT_ORDER = (2, 1, 1, 2)
"""Worker counts of the throughput runs, in order."""
TRIAL_TOPIC = "/afford/trial"
TRIAL_TYPE = "afford_msgs/msg/TrialEvent"

CONVERT_SCRIPT = """
import json, sys
from pathlib import Path
from converters import ridge2009
summary = ridge2009.convert([Path(sys.argv[1])], Path(sys.argv[2]), workers=int(sys.argv[3]))
status = Path("/proc/self/status").read_text().splitlines()
peak = next(int(line.split()[1]) for line in status if line.startswith("VmHWM:")) * 1024
print(json.dumps({"rows": summary.rows, "failed": len(summary.failures), "seconds": summary.seconds,
                  "peak_rss": peak}))
"""


def record_quick_session(folder: Path) -> Path:
    from recorder.ridge2009 import record_session

    return record_session(folder / "quick", quick=True, seed=0)


def clone_trial(source: Path, target: Path, session: str, index: int) -> None:
    """Copy a trial MCAP record by record, giving its trial events another session name and trial index."""
    with open(source, "rb") as stream, open(target, "wb") as sink:
        reader = make_reader(stream)
        header, summary = reader.get_header(), reader.get_summary()
        writer = Writer(sink, chunk_size=1 << 20, compression=CompressionType.ZSTD)
        writer.start(profile=header.profile, library=header.library)
        schemas = {sid: writer.register_schema(s.name, s.encoding, s.data) for sid, s in summary.schemas.items()}
        channels = {cid: writer.register_channel(c.topic, c.message_encoding, schemas[c.schema_id], c.metadata)
                    for cid, c in summary.channels.items()}
        for _, channel, message in reader.iter_messages():
            data = message.data
            if channel.topic == TRIAL_TOPIC:
                event = messages.deserialize(data, TRIAL_TYPE)
                event.session, event.trial_index = session, index
                data = messages.serialize(event, TRIAL_TYPE)
            writer.add_message(channels[channel.id], message.log_time, data, message.publish_time)
        writer.finish()


def build_session(quick: Path, folder: Path, trials: int) -> Path:
    """A session of ``trials`` distinct trials cloned from the quick session's (cycling through them)."""
    sources = sorted(quick.glob("trial-*.mcap"))
    session = folder / f"bench{trials}"
    session.mkdir()
    for index in range(trials):
        clone_trial(sources[index % len(sources)], session / f"trial-{index:05d}.mcap", session.name, index)
    return session


def first_trials(session: Path, folder: Path, trials: int) -> Path:
    """A session of links to the first ``trials`` trial files of ``session``."""
    subset = folder / f"{session.name}-first{trials}"
    subset.mkdir()
    for source in sorted(session.glob("trial-*.mcap"))[:trials]:
        (subset / source.name).symlink_to(source)
    return subset


def convert_in_process(session: Path, out: Path, workers: int) -> dict[str, Any]:
    done = subprocess.run([sys.executable, "-c", CONVERT_SCRIPT, str(session), str(out), str(workers)],
                          check=True, capture_output=True, text=True, cwd=Path(__file__).resolve().parents[1])
    result = json.loads(done.stdout.strip().splitlines()[-1])
    result["trials_per_s"] = round(result["rows"] / result["seconds"], 3)
    return result


def bench_tracker(quick: Path) -> dict[str, Any]:
    """Per trial of the quick session: decode its front-camera frames, then run the particle filter alone
    and the whole video analysis (tracker, background subtraction, appearance, graph cuts) over them."""
    from afford_data.reader import open_bag
    from converters import ridge2009
    from converters.perception.tracker import ParticleFilterTracker, ellipse_from_mask
    from converters.pipeline import trial_windows
    from converters.ridge2009_video import VideoAnalysis

    params = ridge2009.PARAMS.video
    decode_s = track_s = analyse_s = 0.0
    frames = 0
    for path in sorted(quick.glob("trial-*.mcap")):
        with open_bag(path) as bag:
            (window,) = trial_windows(bag)
            analysis = ridge2009.analyse_trial(bag, window)
            start = time.perf_counter()
            video = [(t, image) for t, image in bag.images(ridge2009.VIDEO)]
            decode_s += time.perf_counter() - start
        frames += len(video)
        first = params.colour.quantise(video[0][1])
        tracker = ParticleFilterTracker(first, first, ellipse_from_mask(analysis.video.first_mask),
                                        params.colour.count, params.tracker)
        start = time.perf_counter()
        for _, image in video:
            tracker.step(params.colour.quantise(image))
        track_s += time.perf_counter() - start
        whole = VideoAnalysis(analysis.segmentation, params, seed=0)
        whole.camera = analysis.camera
        start = time.perf_counter()
        for t, image in video:
            whole.add(t, image)
        whole.finish()
        analyse_s += time.perf_counter() - start
    size = "x".join(map(str, video[0][1].shape[1::-1]))
    return {"frames": frames, "size": size, "decode_fps": round(frames / decode_s, 1),
            "tracker_fps": round(frames / track_s, 1), "video_analysis_fps": round(frames / analyse_s, 1),
            "ratio": round(decode_s / track_s, 3), "analysis_ratio": round(decode_s / analyse_s, 3)}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="80 trials for the throughput pair instead of 160")
    parser.add_argument("--session", type=Path, help="a recorded quick ridge2009 session to reuse")
    args = parser.parse_args()
    autogroup = Path("/proc/sys/kernel/sched_autogroup_enabled")
    results: dict[str, Any] = {"quick": args.quick, "load_average_before": round(os.getloadavg()[0], 2),
                               "scheduler_autogroups": autogroup.exists() and autogroup.read_text().strip() == "1"}
    with tempfile.TemporaryDirectory(prefix="bench-convert-") as temporary:
        folder = Path(temporary)
        quick = args.session or record_quick_session(folder)
        large = build_session(quick, folder, 160)
        small = first_trials(large, folder, 16)
        pair = first_trials(large, folder, 80) if args.quick else large
        runs: dict[int, list[dict[str, Any]]] = {1: [], 2: []}
        for repeat, workers in enumerate(THROUGHPUT_ORDER):
            runs[workers].append(convert_in_process(pair, folder / f"throughput-{repeat}.parquet", workers))
        one, two = (max(runs[w], key=lambda run: run["trials_per_s"]) for w in (1, 2))
        results["throughput"] = {"trials": one["rows"], "order": list(THROUGHPUT_ORDER),
                                 "one_worker_trials_per_s": one["trials_per_s"],
                                 "two_workers_trials_per_s": two["trials_per_s"],
                                 "every_run_trials_per_s": {str(w): [r["trials_per_s"] for r in runs[w]]
                                                            for w in (1, 2)},
                                 "ratio": round(two["trials_per_s"] / one["trials_per_s"], 3)}
        small_run = convert_in_process(small, folder / "small.parquet", 1)
        large_run = one if pair is large else convert_in_process(large, folder / "large.parquet", 1)
        results["memory"] = {"small_trials": small_run["rows"], "large_trials": large_run["rows"],
                             "small_peak_rss_mb": round(small_run["peak_rss"] / 1e6, 1),
                             "large_peak_rss_mb": round(large_run["peak_rss"] / 1e6, 1),
                             "ratio": round(large_run["peak_rss"] / small_run["peak_rss"], 3)}
        results["tracker"] = bench_tracker(quick)
    results["load_average_after"] = round(os.getloadavg()[0], 2)
    throughput, memory, tracker = results["throughput"], results["memory"], results["tracker"]
    every = throughput["every_run_trials_per_s"]
    print(f"throughput  {throughput['trials']} trials: 1 worker {throughput['one_worker_trials_per_s']:.2f} trials/s, "
          f"2 workers {throughput['two_workers_trials_per_s']:.2f} trials/s (best of {every['1']} and "
          f"{every['2']}); ratio {throughput['ratio']:.3f}")
    print(f"tracker     {tracker['frames']} frames of {tracker['size']}: decoding {tracker['decode_fps']:.0f} "
          f"frames/s, particle filter {tracker['tracker_fps']:.0f} frames/s (ratio {tracker['ratio']:.3f}), "
          f"whole video analysis {tracker['video_analysis_fps']:.0f} frames/s "
          f"(ratio {tracker['analysis_ratio']:.3f})")
    print(f"memory      {memory['large_trials']} trials → {memory['large_peak_rss_mb']} MB peak RSS, "
          f"{memory['small_trials']} → {memory['small_peak_rss_mb']} MB; ratio {memory['ratio']:.3f}")
    print(f"load average {results['load_average_before']} before, {results['load_average_after']} after "
          f"({os.cpu_count()} CPUs; CPU shared by session: {results['scheduler_autogroups']})")
    results["targets"] = TARGETS
    results["met"] = {"throughput": throughput["ratio"] >= TARGETS["throughput"],
                      "memory": memory["ratio"] <= TARGETS["memory"]}
    for name, ok in results["met"].items():
        print(f"{name:10s} ratio {results[name]['ratio']:.3f} (target {'≥' if name == 'throughput' else '≤'} "
              f"{TARGETS[name]}): {'met' if ok else 'MISSED'}")
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(json.dumps(results, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
