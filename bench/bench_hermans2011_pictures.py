"""hermans2011's stored pictures (``converters.hermans2011``: JPEG quality 90 in ``image_jpeg``) against lossless
PNG, on a real 768 × 480 recording, side by side in one run:

- size: mean bytes a picture, PNG (OpenCV, zlib level 3) against JPEG q90, and the 375-picture table's pictures;
- error: the JPEG's RMS error against the recorded frame per RGB channel and in grey (8-bit units, and PSNR),
  beside the camera model's own sensor noise on the same pictures (``recorder.variability.noisy_colour`` with the
  hermans2011 camera's spec applied to each frame: the std of what it adds) and at flat grey levels;
- features: the L1 change of the LAB colour histogram that the codec makes, beside the change one more draw of
  the sensor noise makes (why the converter computes the histogram from the decoded JPEG);
- determinism: each frame encoded twice gives the same bytes.

Records 3 instances × 2 views (seed 3, about a minute on 2 cores) unless ``--session`` names a viewing session.
Writes bench/results/hermans2011_pictures.json; exits 1 when an encoding is not deterministic.

    .venv/bin/python bench/bench_hermans2011_pictures.py [--session DIR]
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import tempfile
from pathlib import Path

import cv2
import numpy as np

from afford_data.reader import image_pixels, open_bag
from converters import hermans2011 as converter
from recorder import hermans2011 as recorder
from recorder.variability import load_model, noisy_colour

RESULTS = Path(__file__).resolve().parent / "results" / "hermans2011_pictures.json"
INSTANCES = "ball_01,towel_01,shoe_01"
PICTURES = 375


def frames(session: Path) -> list[np.ndarray]:
    """Every recorded picture of a viewing session, in trial order."""
    found = []
    for trial in sorted(session.glob("trial-*.mcap")):
        with open_bag(trial, None) as bag:
            found += [image_pixels(message) for _, _, message in bag.messages([converter.IMAGE])]
    return found


def png(rgb: np.ndarray) -> bytes:
    """What the converter stored before (version 2): lossless PNG, zlib level 3."""
    ok, data = cv2.imencode(".png", cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR), [cv2.IMWRITE_PNG_COMPRESSION, 3])
    assert ok
    return data.tobytes()


def rms(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.sqrt(np.mean((a.astype(np.float64) - b) ** 2)))


def grey(rgb: np.ndarray) -> np.ndarray:
    return cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY)


def measure(pictures: list[np.ndarray]) -> dict:
    spec = load_model("hermans2011", "paper").sensor("camera")
    rng = np.random.default_rng(0)
    jpegs = [converter.encode_jpeg(f) for f in pictures]
    decoded = [converter.decode_jpeg(j) for j in jpegs]
    noisy = [noisy_colour(f, rng, spec) for f in pictures]
    png_bytes = np.mean([len(png(f)) for f in pictures])
    jpeg_bytes = np.mean([len(j) for j in jpegs])
    codec_rms = np.mean([rms(d, f) for d, f in zip(decoded, pictures, strict=True)])
    lab = [converter.lab_histogram(f) for f in pictures]
    return {
        "pictures": len(pictures), "size": list(pictures[0].shape[:2]), "jpeg_quality": converter.JPEG_QUALITY,
        "png_kB": png_bytes / 1e3, "jpeg_kB": jpeg_bytes / 1e3, "ratio": png_bytes / jpeg_bytes,
        f"png_MB_{PICTURES}": PICTURES * png_bytes / 1e6, f"jpeg_MB_{PICTURES}": PICTURES * jpeg_bytes / 1e6,
        "jpeg_rms_rgb": codec_rms, "jpeg_psnr_db": 20 * np.log10(255 / codec_rms),
        "jpeg_rms_grey": np.mean([rms(grey(d), grey(f)) for d, f in zip(decoded, pictures, strict=True)]),
        "sensor_std_rgb": np.mean([(n.astype(np.float64) - f).std() for n, f in zip(noisy, pictures, strict=True)]),
        "sensor_std_grey": np.mean([(grey(n).astype(np.float64) - grey(f)).std()
                                    for n, f in zip(noisy, pictures, strict=True)]),
        "sensor_std_at_level": {level: float(noisy_colour(np.full((200, 200, 3), level, np.uint8), rng, spec).std())
                                for level in (32, 64, 128, 192)},
        "lab_l1_codec": [float(np.abs(converter.lab_histogram(d) - h).sum()) for d, h in zip(decoded, lab,
                                                                                              strict=True)],
        "lab_l1_sensor_draw": [float(np.abs(converter.lab_histogram(n) - h).sum()) for n, h in zip(noisy, lab,
                                                                                                    strict=True)],
        "deterministic": all(converter.encode_jpeg(f.copy()) == j for f, j in zip(pictures, jpegs, strict=True)),
    }


def rounded(value: object) -> object:
    """Floats to 3 decimals, in lists and dicts too (the JSON's figures)."""
    if isinstance(value, float):
        return round(value, 3)
    if isinstance(value, list):
        return [rounded(v) for v in value]
    if isinstance(value, dict):
        return {k: rounded(v) for k, v in value.items()}
    return value


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--session", type=Path, help="a hermans2011 viewing session (default: record one)")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as scratch:
        session = args.session or recorder.record_session(Path(scratch) / "session", instances=INSTANCES, views=2,
                                                          seed=3)
        results = measure(frames(session))
    results = {key: rounded(value) for key, value in results.items()}
    results["machine"] = {"python": platform.python_version(), "opencv": cv2.__version__}
    print(f"{results['pictures']} pictures {results['size'][1]}x{results['size'][0]}: PNG {results['png_kB']:.1f} kB, "
          f"JPEG q{results['jpeg_quality']} {results['jpeg_kB']:.1f} kB ({results['ratio']:.1f}x); "
          f"{PICTURES} pictures {results[f'png_MB_{PICTURES}']:.0f} MB against {results[f'jpeg_MB_{PICTURES}']:.1f} MB")
    print(f"JPEG error {results['jpeg_rms_rgb']:.2f} RMS per RGB channel (PSNR {results['jpeg_psnr_db']:.1f} dB), "
          f"{results['jpeg_rms_grey']:.2f} in grey; sensor noise std {results['sensor_std_rgb']:.2f} per channel, "
          f"{results['sensor_std_grey']:.2f} in grey")
    print(f"LAB histogram L1 change: codec {min(results['lab_l1_codec']):.2f}-{max(results['lab_l1_codec']):.2f}, "
          f"one more sensor draw {min(results['lab_l1_sensor_draw']):.2f}-{max(results['lab_l1_sensor_draw']):.2f}")
    RESULTS.parent.mkdir(exist_ok=True)
    RESULTS.write_text(json.dumps(results, indent=2, sort_keys=True) + "\n")
    return 0 if results["deterministic"] else 1


if __name__ == "__main__":
    sys.exit(main())
