#!/usr/bin/env bash
# sapien depends on opencv-python, which ships the same `cv2` package as opencv-python-headless.
# Installing both leaves one overwriting the other; remove both and reinstall only the headless build
# (no GUI libraries needed on a server), then prove that exactly one working cv2 is importable.
set -euo pipefail
py="$1"
version=$("$py" -m pip show opencv-python-headless 2>/dev/null | awk '/^Version:/ {print $2}')
if "$py" -m pip show opencv-python >/dev/null 2>&1; then
  "$py" -m pip uninstall --quiet -y opencv-python opencv-python-headless
  "$py" -m pip install --quiet --no-deps --force-reinstall "opencv-python-headless${version:+==$version}"
fi
"$py" - <<'PY'
import importlib.metadata as md
import cv2
present = []
for name in ("opencv-python", "opencv-python-headless", "opencv-contrib-python",
             "opencv-contrib-python-headless"):
    try:
        md.version(name)
        present.append(name)
    except md.PackageNotFoundError:
        pass
assert present == ["opencv-python-headless"], f"expected only opencv-python-headless, found {present}"
assert cv2.imdecode is not None and cv2.__version__, "cv2 does not import cleanly"
PY
