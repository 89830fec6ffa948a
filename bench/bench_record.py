"""Recording speed benchmarks (issue 12), measured side by side in one run and printed as ratios (also
bench/results/record.json).

* overhead: per render preset, a recorded ridge2009 trial (``record_trial``: messages, serialisation, zstd,
  the file) against the bare SAPIEN loop on the same ``Push``: the same physics steps, the same captures
  (``update_render`` + ``take_picture``) and the readback of the same pictures at the same points (a video
  frame's just before the next capture, as the recorder reads it), nothing else. One process,
  after a warm-up; the pair is alternated (recorded, bare, bare, recorded, ...) and the faster run of each
  kind counted (a drift in the machine's speed hits both alike). Target ≤ 1.10 in every preset. The CPU
  seconds of the process (all its threads, lavapipe's included) are taken beside the wall-clock seconds:
  on a machine shared with other work their ratio is the steadier figure. The recorded trial runs at the
  default ``--variability paper`` (the cameras' image noise is drawn on every video frame, a sensor model's
  cost) and at ``none`` (recording alone: messages, serialisation, zstd, the file); the bare loop is the same
  for both (the variability draw moves the scene, never the renders or steps).
* frames/s: ``afford record ridge2009`` of a book and a can push at 640×480 with the full sensor set (stereo
  intensity and noisy depth, colour video, masks, ground-truth depth, joint states), timed from process
  start to exit: video frames per second. Against ManiSkill3 ``PushCube-v1`` + ``RecordEpisode`` (640×480
  rgbd, ``physx_cpu``, minimal shader) when ``--maniskill PYTHON`` names an interpreter that has
  ``mani_skill`` (its frames/s exclude env creation, as issue 12 measured them), else issue 12's measured
  9–10 frames/s (9.5). Targets: the fast preset ≥ 2.5×, the default (paper) ≥ 1.5×.
  ``--baseline-tree DIR`` (a checkout of an older commit) records the same with that code: before/after.
* workers: 2 workers against 1 recording the same four pushes (the sliding objects) at 640×480, in the
  order 2, 1, 1, 2, the faster of each count counted; each run includes starting its workers.
* session: one push of each of the eight objects with 2 workers, seconds and bytes; ×20 is a default
  160-trial session (extrapolated: the default session pushes each object 20 times).
* floor: per preset (``--quick``: the default one), the bare loop of one push of each of the eight objects in
  one process, and the same pushes with physics alone (no cameras): ×20 is what the default session's steps
  and renders cost before anything is recorded, so whether its 12-minute target is reachable here at all.
* accuracy: per preset (and paper with ``--image-codec jpeg``) a quick session converted by the ridge2009
  converter and compared with the simulator's truth: segmentation IoU against ``/groundtruth/stereo/mask``
  and the tracker's median centre error against the video masks' centroids (the measurement of
  ``tests/conversion``).

On a shared machine the load average is printed and stored beside the figures; they only mean something
when it is low. Usage: ``python bench/bench_record.py [--quick] [--maniskill PYTHON] [--baseline-tree DIR]``.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from recorder import ridge2009
from recorder.scene import DEFAULT_RENDER, RENDER_PRESETS
from recorder.sensors import Camera
from recorder.session import TrialTask

ROOT = Path(__file__).resolve().parents[1]
RESULTS = Path(__file__).parent / "results" / "record.json"
SESSION_TARGET_S = 12 * 60
TARGETS = {"overhead": 1.10, "fps_fast": 2.5, "fps_paper": 1.5, "session_s": SESSION_TARGET_S}
MANISKILL_REFERENCE_FPS = 9.5
"""Issue 12's measurement of ManiSkill3 3.0.1 on this machine: 9.0–9.85 frames/s."""
FPS_OBJECTS = "book,pepsi_can"
WORKER_OBJECTS = "book,cd_box,tea_box,drink_carton"
SESSION_REPEATS = 20
PARTS = ("overhead", "fps", "workers", "session", "floor", "accuracy")
VARIABILITY = ("paper", "none")

MANISKILL_SCRIPT = """
import json, sys, tempfile, time
import gymnasium as gym
import mani_skill.envs  # noqa: F401
from mani_skill.utils.wrappers.record import RecordEpisode
steps = int(sys.argv[1])
env = gym.make("PushCube-v1", obs_mode="rgbd", sim_backend="physx_cpu",
               sensor_configs=dict(width=640, height=480, shader_pack="minimal"))
with tempfile.TemporaryDirectory() as out:
    env = RecordEpisode(env, out, save_trajectory=True, save_video=False)
    env.reset(seed=0)
    env.action_space.seed(0)
    start = time.perf_counter()
    for _ in range(steps):
        obs, *_ = env.step(env.action_space.sample())
    seconds = time.perf_counter() - start
    env.close()
print(json.dumps({"frames": steps, "seconds": seconds, "fps": steps / seconds}))
"""


# --- overhead ------------------------------------------------------------------------------------------


class PhysicsOnly:
    """An observer of a push built without cameras: the physics steps and the arm's motion, nothing else."""

    def event(self, push: ridge2009.Push, phase: str) -> None:
        pass

    def stepped(self, push: ridge2009.Push) -> None:
        pass


class BareLoop:
    """The bare loop's observer: McapLog's captures and readbacks at the same steps (a video frame read back
    before the next capture or phase, as the recorder does), nothing converted or written."""

    def __init__(self, push: ridge2009.Push) -> None:
        self.video_every = round(1.0 / push.stage.spec.timestep) // push.config.fps
        self.video = False
        self.frames = 0
        self.rendering: Camera | None = None

    def event(self, push: ridge2009.Push, phase: str) -> None:
        self._read_back()
        if phase == "pre_capture":
            push.stereo.capture()
            _read_pictures(push.stereo, depth=True)
        elif phase == "action_start":
            self.video = True
            self._frame(push)
        elif phase == "post_capture":
            self.video = False

    def stepped(self, push: ridge2009.Push) -> None:
        if self.video and push.stage.steps % self.video_every == 0:
            self._frame(push)

    def _frame(self, push: ridge2009.Push) -> None:
        self._read_back()
        push.front.capture()  # update_render + take_picture
        self.rendering = push.front
        self.frames += 1

    def _read_back(self) -> None:
        if self.rendering is not None:
            _read_pictures(self.rendering, depth=False)
            self.rendering = None


def _read_pictures(camera: Camera, *, depth: bool) -> None:
    """Read back the pictures the recorder reads from ``camera``, with SAPIEN's own calls."""
    if camera.shader == "minimal":
        names = ["Color", "PositionSegmentation"]
    else:
        names = ["Color", "Segmentation"] + (["Position"] if depth else [])
    for name in names:
        camera._component.get_picture(name)  # the bare SAPIEN readback, nothing on top


_WARM: set[str] = set()
"""The presets this process has rendered and recorded with (warm-up done)."""


def _timed(run: Any) -> tuple[float, float]:
    """Wall-clock and CPU seconds (this process, all threads) of ``run()``."""
    wall, cpu = time.perf_counter(), time.process_time()
    run()
    return time.perf_counter() - wall, time.process_time() - cpu


def overhead(preset: str, pairs: int, folder: Path, variability: str) -> dict[str, Any]:
    """Seconds of the recorded trial and of the bare loop (best of ``pairs`` alternated runs each), wall-clock
    and CPU."""
    config = ridge2009.make_config(objects="book", pushes=1, render=preset, variability=variability)
    task = TrialTask(ridge2009.PROTOCOL, config.to_json(), "bench", 0, 0, str(folder / f"{preset}.mcap"), {})

    def recorded() -> None:
        summary = ridge2009.record_trial(task)
        os.unlink(task.path)
        times["frames"] = summary["video_frames"]

    def bare() -> None:
        push = ridge2009.Push(config, "book", task.seed)
        loop = BareLoop(push)
        push.run(loop)
        times["bare_frames"] = loop.frames

    times: dict[str, Any] = {}
    if preset not in _WARM:  # the shaders compile on a process's first pictures, the serialisers on its first
        bare()  # recording
        recorded()
        _WARM.add(preset)
    runs: dict[str, list[tuple[float, float]]] = {"recorded": [], "bare": []}
    for pair in range(pairs):
        order = (recorded, bare) if pair % 2 == 0 else (bare, recorded)
        for run in order:
            runs["recorded" if run is recorded else "bare"].append(_timed(run))
    assert times["frames"] == times["bare_frames"], times
    wall = {kind: min(w for w, _ in values) for kind, values in runs.items()}
    cpu = {kind: min(c for _, c in values) for kind, values in runs.items()}
    return {"preset": preset, "variability": variability, "frames": times["frames"],
            "recorded_s": round(wall["recorded"], 3), "bare_s": round(wall["bare"], 3),
            "recorded_cpu_s": round(cpu["recorded"], 3), "bare_cpu_s": round(cpu["bare"], 3),
            "runs": {k: [[round(w, 3), round(c, 3)] for w, c in vs] for k, vs in runs.items()},
            "ratio": round(wall["recorded"] / wall["bare"], 4), "cpu_ratio": round(cpu["recorded"] / cpu["bare"], 4)}


def floor(preset: str) -> dict[str, Any]:
    """The bare loop and physics alone for one push of each object (the default session's trial mix), and
    what 20 of each cost: the default session before anything is recorded, in one process."""
    config = ridge2009.make_config(pushes=1, render=preset)
    frames = renders = 0
    bare_s = physics_s = 0.0
    for index in range(config.trials):
        object_id, _ = config.trial(index)
        push = ridge2009.Push(config, object_id, index)
        loop = BareLoop(push)
        bare_s += _timed(lambda: push.run(loop))[0]  # noqa: B023 (run at once)
        frames += loop.frames
        renders += loop.frames + 1  # the video and the stereo capture
        physics = ridge2009.Push(config, object_id, index, render=False)
        physics_s += _timed(lambda: physics.run(PhysicsOnly()))[0]  # noqa: B023 (run at once)
    session_s = bare_s * SESSION_REPEATS
    return {"preset": preset, "trials": config.trials, "frames": frames, "renders": renders,
            "bare_s": round(bare_s, 2), "physics_s": round(physics_s, 2),
            "bare_fps": round(frames / bare_s, 2), "default_session_bare_s": round(session_s, 1),
            "default_session_physics_s": round(physics_s * SESSION_REPEATS, 1),
            "fps_for_target": round(frames * SESSION_REPEATS / SESSION_TARGET_S, 1),
            "extrapolated": f"{config.trials} trials × {SESSION_REPEATS}, one process"}


# --- whole recordings in a fresh process -----------------------------------------------------------------


def record_cli(out: Path, objects: str, *, workers: int = 1, preset: str = "paper",
               tree: Path | None = None) -> dict[str, Any]:
    """``afford record ridge2009 --objects OBJECTS --pushes 1`` at the default 640×480, timed from process
    start to exit; with ``tree``, that checkout's code (which may predate ``--render``)."""
    command = [sys.executable, "-c", "import sys; from afford_data.cli import main; sys.exit(main())", "record",
               "ridge2009", "--out", str(out), "--objects", objects, "--pushes", "1", "--workers", str(workers)]
    environment = dict(os.environ)
    if tree is None:
        command += ["--render", preset]
    else:
        environment["PYTHONPATH"] = str(tree)
    start = time.perf_counter()
    subprocess.run(command, check=True, capture_output=True, env=environment, cwd=tree or ROOT)
    seconds = time.perf_counter() - start
    state = json.loads((out / "session.json").read_text())
    frames = sum(trial["video_frames"] for trial in state["trials"])
    size = sum(path.stat().st_size for path in out.glob("trial-*.mcap"))
    return {"trials": len(state["trials"]), "frames": frames, "seconds": round(seconds, 3),
            "fps": round(frames / seconds, 3), "bytes": size}


def maniskill(python: str, frames: int) -> dict[str, Any]:
    """ManiSkill3's frames/s on PushCube-v1 at 640×480 (env creation excluded)."""
    done = subprocess.run([python, "-c", MANISKILL_SCRIPT, str(frames)], check=True, capture_output=True, text=True)
    return json.loads(done.stdout.strip().splitlines()[-1])


def workers(folder: Path, objects: str) -> dict[str, Any]:
    runs: dict[int, list[dict[str, Any]]] = {1: [], 2: []}
    for position, count in enumerate((2, 1, 1, 2)):
        runs[count].append(record_cli(folder / f"workers-{count}-{position}", objects, workers=count))
    best = {count: min(result["seconds"] for result in results) for count, results in runs.items()}
    return {"trials": runs[1][0]["trials"], "one_worker_s": best[1], "two_workers_s": best[2],
            "runs": {str(count): [r["seconds"] for r in results] for count, results in runs.items()},
            "ratio": round(best[1] / best[2], 4)}


# --- the converter's accuracy --------------------------------------------------------------------------


def _recorded_truth() -> Any:
    """``recorded_truth`` of tests/conversion/conftest.py: the measurement the ground-truth tests make."""
    spec = importlib.util.spec_from_file_location("conversion_conftest", ROOT / "tests" / "conversion" / "conftest.py")
    assert spec is not None and spec.loader is not None
    module = sys.modules[spec.name] = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.recorded_truth


def accuracy(preset: str, codec: str, folder: Path, objects: str | None) -> dict[str, Any]:
    from afford_data.reader import open_bag
    from converters import ridge2009 as converter
    from converters.pipeline import trial_windows

    recorded_truth = _recorded_truth()
    session = ridge2009.record_session(folder / f"accuracy-{preset}-{codec}", quick=True, seed=0, render=preset,
                                       image_codec=codec, objects=objects)
    ious, tracker = {}, {}
    for path in sorted(session.glob("trial-*.mcap")):
        with open_bag(path) as bag:
            (window,) = trial_windows(bag)
            analysis, truth = converter.analyse_trial(bag, window), recorded_truth(bag)
        name, mask = analysis.row["object"], analysis.segmentation.mask
        ious[name] = float(np.count_nonzero(mask & truth.stereo_mask) / np.count_nonzero(mask | truth.stereo_mask))
        true_centres = np.array([truth.centres_px[t] for t in analysis.video.times_ns])
        tracker[name] = float(np.nanmedian(np.hypot(*(analysis.video.centres_px - true_centres).T)))
    return {"preset": preset, "image_codec": codec, "trials": len(ious), "iou_min": round(min(ious.values()), 4),
            "iou_mean": round(float(np.mean(list(ious.values()))), 4),
            "tracker_median_px_max": round(max(tracker.values()), 3), "iou": ious, "tracker_median_px": tracker}


# --- report ----------------------------------------------------------------------------------------------


def report(results: dict[str, Any]) -> dict[str, bool]:
    """Print the figures of the parts that ran; returns which targets they meet."""
    met: dict[str, bool] = {}
    for row in results.get("overhead", []):
        print(f"overhead   {row['preset']:5s} variability {row['variability']:5s} {row['frames']} frames: recorded "
              f"{row['recorded_s']:.2f} s, bare loop {row['bare_s']:.2f} s; ratio {row['ratio']:.3f} (target ≤ "
              f"{TARGETS['overhead']}); CPU {row['recorded_cpu_s']:.2f} s against {row['bare_cpu_s']:.2f} s, "
              f"ratio {row['cpu_ratio']:.3f}")
    if "overhead" in results:
        for variability in VARIABILITY:
            rows = [row for row in results["overhead"] if row["variability"] == variability]
            met[f"overhead ({variability})"] = all(row["ratio"] <= TARGETS["overhead"] for row in rows)
    if "fps" in results:
        reference = results["maniskill"]
        for name, row in results["fps"].items():
            print(f"frames/s   {name:8s} {row['frames']} frames of {row['trials']} trials in {row['seconds']:.1f} s "
                  f"(process start included): {row['fps']:.1f} frames/s, {row['fps'] / reference['fps']:.2f}× "
                  "ManiSkill3")
        print(f"ManiSkill3 {reference['fps']:.2f} frames/s ({reference['source']})")
        met.update({f"fps_{name}": results["fps"][name]["fps"] / reference["fps"] >= TARGETS[f"fps_{name}"]
                    for name in RENDER_PRESETS})
    if "workers" in results:
        w = results["workers"]
        print(f"workers    {w['trials']} trials: 1 worker {w['one_worker_s']:.1f} s, 2 workers "
              f"{w['two_workers_s']:.1f} s; ratio {w['ratio']:.3f}")
    if "session" in results:
        s = results["session"]
        print(f"session    {s['trials']} trials with 2 workers: {s['seconds']:.1f} s, {s['bytes'] / 1e6:.1f} MB → "
              f"default 160-trial session ≈ {s['default_session_s'] / 60:.1f} min, "
              f"{s['default_session_bytes'] / 1e9:.2f} GB ({s['extrapolated']})")
        met["session_s"] = s["default_session_s"] <= TARGETS["session_s"]
    for row in results.get("floor", []):
        print(f"floor      {row['preset']:5s} bare loop of {row['trials']} trials, one process: {row['bare_s']:.1f} s "
              f"for {row['frames']} frames ({row['renders']} renders, {row['bare_fps']:.1f} frames/s), physics alone "
              f"{row['physics_s']:.1f} s → default session ≥ {row['default_session_bare_s'] / 60:.1f} min before "
              f"recording (physics {row['default_session_physics_s'] / 60:.1f} min; {row['extrapolated']}); "
              f"{SESSION_TARGET_S // 60} min needs {row['fps_for_target']:.1f} frames/s")
    for row in results.get("accuracy", []):
        print(f"accuracy   {row['preset']:5s} {row['image_codec']:4s} {row['trials']} trials: segmentation IoU min "
              f"{row['iou_min']:.3f} mean {row['iou_mean']:.3f}; tracker median error max "
              f"{row['tracker_median_px_max']:.2f} px")
    print(f"load average {results['load_average_before']} before, {results['load_average_after']} after "
          f"({results['cpus']} CPUs); parts run: {', '.join(results['parts'])}")
    for name, ok in met.items():
        target = TARGETS[name.split(" ")[0]]
        print(f"{name:20s} target {target}: {'met' if ok else 'MISSED'}")
    return met


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true",
                        help="one pair per preset, two objects for workers, the default preset's floor, four "
                             "objects for accuracy")
    parser.add_argument("--maniskill", metavar="PYTHON", help="an interpreter with mani_skill installed")
    parser.add_argument("--baseline-tree", type=Path, metavar="DIR", help="older code to record with, for before/after")
    parser.add_argument("--parts", default=",".join(PARTS), help=f"comma-separated parts to run (default all: "
                        f"{','.join(PARTS)}); the targets of the parts left out are not judged")
    parser.add_argument("--results", type=Path, default=RESULTS, help=f"where the figures go (default {RESULTS})")
    args = parser.parse_args()
    parts = set(args.parts.split(","))
    if not parts <= set(PARTS):
        parser.error(f"--parts takes {', '.join(PARTS)}, got {args.parts}")
    results: dict[str, Any] = {"quick": args.quick, "parts": sorted(parts),
                               "load_average_before": round(os.getloadavg()[0], 2),
                               "cpus": len(os.sched_getaffinity(0))}
    with tempfile.TemporaryDirectory(prefix="bench-record-") as scratch:
        folder = Path(scratch)
        if "overhead" in parts:
            results["overhead"] = [overhead(preset, 1 if args.quick else 3, folder, variability)
                                   for preset in RENDER_PRESETS for variability in VARIABILITY]
        if "fps" in parts:
            results["fps"] = {preset: record_cli(folder / f"fps-{preset}", FPS_OBJECTS, preset=preset)
                              for preset in RENDER_PRESETS}
            if args.baseline_tree is not None:
                results["fps"]["baseline"] = record_cli(folder / "fps-baseline", FPS_OBJECTS, tree=args.baseline_tree)
            results["maniskill"] = (
                {"source": args.maniskill, **maniskill(args.maniskill, results["fps"]["paper"]["frames"])}
                if args.maniskill else {"source": "issue 12's measurement", "fps": MANISKILL_REFERENCE_FPS})
        if "workers" in parts:
            results["workers"] = workers(folder, ",".join(WORKER_OBJECTS.split(",")[:2]) if args.quick
                                         else WORKER_OBJECTS)
        if "session" in parts:
            session = record_cli(folder / "session", ",".join(ridge2009.AFFORDANCES), workers=2)
            results["session"] = {**session, "default_session_s": round(session["seconds"] * SESSION_REPEATS, 1),
                                  "default_session_bytes": session["bytes"] * SESSION_REPEATS,
                                  "extrapolated": f"{session['trials']} trials × {SESSION_REPEATS}"}
        if "floor" in parts:
            results["floor"] = [floor(preset) for preset in ([DEFAULT_RENDER] if args.quick else RENDER_PRESETS)]
        if "accuracy" in parts:
            objects = "book,cd_box,pepsi_can,tennis_ball_tube" if args.quick else None
            variants = [(preset, "raw") for preset in RENDER_PRESETS] + [("paper", "jpeg")]
            results["accuracy"] = [accuracy(preset, codec, folder, objects) for preset, codec in variants]
    results["load_average_after"] = round(os.getloadavg()[0], 2)
    results["targets"] = TARGETS
    results["met"] = report(results)
    args.results.parent.mkdir(parents=True, exist_ok=True)
    args.results.write_text(json.dumps(results, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
