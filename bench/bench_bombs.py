"""Decompression bombs: peak RSS of ``afford info``, ``doctor`` and ``recover`` on hostile files against the
same verb on the honest recording they were made from, printed as ratios (also bench/results/bombs.json).

The honest file holds 640×480 RGB-D frames in the recorder's 1 MiB chunks. Each hostile twin has one chunk
replaced: a zstd or lz4 frame of 1 GiB of zeros claiming its true size or 100 bytes, a chunk claiming 2^40
bytes, and a frame of 1 GiB claiming 200 MiB (under the 256 MiB chunk limit, so it is decompressed up to its
claim before it is found to lie: the worst case the limit allows, reported apart). Target: the peak on each
other bomb within 2× of the honest file's peak with the same verb; the extra megabytes are also given in
units of the largest honest chunk.

Usage: ``python bench/bench_bombs.py``.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).parent.parent / "tests" / "io"))

from bench_io import COLOR, DEPTH, PERIOD_NS, T0, frames
from iohelpers import lz4_bomb, write_recording, write_with_bomb, zstd_bomb

from afford_data import messages as m
from afford_data import salvage

RESULTS = Path(__file__).parent / "results" / "bombs.json"
TARGET = 2.0
BOMB = 1 << 30
VICTIM = 3
FRAMES = 60
UNDER_LIMIT = "zstd 1 GiB, claims 200 MiB"

# The verb in a process of its own, reporting VmHWM (this address space's peak; ru_maxrss would include the
# forking parent's).
VERB_SCRIPT = """
import contextlib, os, sys
from pathlib import Path
from afford_data.cli import main
with open(os.devnull, "w") as sink, contextlib.redirect_stdout(sink), contextlib.redirect_stderr(sink):
    code = main(sys.argv[1:])
status = Path("/proc/self/status").read_text().splitlines()
print(code, next(int(line.split()[1]) for line in status if line.startswith("VmHWM:")) * 1024)
"""


def peak(*args: str) -> tuple[int, int]:
    """``(exit code, peak RSS in bytes)`` of one ``afford`` verb."""
    done = subprocess.run([sys.executable, "-c", VERB_SCRIPT, *args], check=True, capture_output=True, text=True)
    code, rss = done.stdout.split()
    return int(code), int(rss)


def corpus(folder: Path) -> dict[str, Path]:
    items = []
    for i, (rgb, depth) in enumerate(frames(FRAMES)):
        t = T0 + i * PERIOD_NS
        items += [(COLOR, t, m.image_from_array(rgb, "rgb8", t, "camera_color_optical")),
                  (DEPTH, t, m.image_from_array(depth, "16UC1", t, "camera_color_optical"))]
    zstd_body, lz4_body = zstd_bomb(BOMB), lz4_bomb(BOMB)
    cases = {"zstd 1 GiB, claims 1 GiB": ("zstd", zstd_body, BOMB),
             "zstd 1 GiB, claims 100 B": ("zstd", zstd_body, 100),
             "lz4 1 GiB, claims 1 GiB": ("lz4", lz4_body, BOMB), "lz4 1 GiB, claims 100 B": ("lz4", lz4_body, 100),
             "zstd, claims 2^40 B": ("zstd", None, 1 << 40),
             UNDER_LIMIT: ("zstd", zstd_body, 200 << 20)}
    files = {"honest": write_recording(folder / "honest.mcap", items, fsync=False)}
    for number, (name, (compression, body, claim)) in enumerate(cases.items()):
        files[name] = write_with_bomb(folder / f"bomb-{number}.mcap", items, VICTIM, body, claim,
                                      compression=compression, fsync=False)
    return files


def main() -> int:
    with tempfile.TemporaryDirectory(prefix="bench-bombs-") as folder:
        files = corpus(Path(folder))
        largest = max(chunk.uncompressed_size for chunk in salvage.scan(files["honest"]).chunks)
        results: dict[str, Any] = {"largest_honest_chunk_mb": round(largest / 1e6, 2),
                                   "limit_mb": round(salvage.max_chunk_bytes() / 1e6, 1),
                                   "load_average_before": round(os.getloadavg()[0], 2), "verbs": {}}
        print(f"largest honest chunk {largest / 1e6:.2f} MB; chunk limit {results['limit_mb']} MB")
        for verb in ("info", "doctor", "recover"):
            rows: dict[str, Any] = {}
            for name, path in files.items():
                args = [verb, str(path)] + ([str(Path(folder) / "out.mcap"), "--force"] if verb == "recover" else [])
                code, rss = peak(*args)
                rows[name] = {"exit": code, "peak_rss_mb": round(rss / 1e6, 1)}
            honest = rows["honest"]["peak_rss_mb"]
            for name, row in rows.items():
                row["ratio"] = round(row["peak_rss_mb"] / honest, 3)
                row["extra_in_largest_chunks"] = round((row["peak_rss_mb"] - honest) * 1e6 / largest, 1)
                print(f"{verb:7s} {name:28s} exit {row['exit']}  peak {row['peak_rss_mb']:7.1f} MB  "
                      f"ratio {row['ratio']:.3f}  extra {row['extra_in_largest_chunks']:7.1f} × largest chunk")
            results["verbs"][verb] = rows
    ratios = [row["ratio"] for rows in results["verbs"].values() for name, row in rows.items() if name != UNDER_LIMIT]
    results["ratio"] = max(ratios)
    results["under_limit_ratio"] = max(rows[UNDER_LIMIT]["ratio"] for rows in results["verbs"].values())
    results["target"] = TARGET
    results["met"] = results["ratio"] <= TARGET
    results["load_average_after"] = round(os.getloadavg()[0], 2)
    print(f"bombs over the limit or lying below it: worst ratio {results['ratio']:.3f} (target ≤ {TARGET}): "
          f"{'met' if results['met'] else 'MISSED'}")
    print(f"{UNDER_LIMIT} (the worst the limit allows: read up to its claim): worst ratio "
          f"{results['under_limit_ratio']:.3f}; lower {salvage.MAX_CHUNK_BYTES_ENV} to bound it")
    print(f"load average {results['load_average_before']} before, {results['load_average_after']} after")
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(json.dumps(results, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
