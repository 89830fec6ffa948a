"""Contour signatures: angle signature, arc-length resampling, CCS-packed Fourier coefficients and the
projection onto dilated, shifted Daubechies scaling functions (the iCub "wavelet encoder", not a DWT).
"""

from __future__ import annotations

from functools import cache

import numpy as np
import pywt


def angle_signature(points: np.ndarray, *, ref_angle: float = 0.0, window: int = 2,
                    circular: bool = False) -> np.ndarray:
    """Outward-normal angle (degrees) at each point of a closed contour, averaged over a window.

    φ_i = atan2(y_{i+1} − y_i, x_{i+1} − x_i) with p_N ≡ p_0; n_i = (φ_i + 90 + ref_angle) mod 360;
    θ_i = mean of n over the circular window i − window … i + window. The original takes the plain
    arithmetic mean (windows straddling 0/360 average across it); ``circular`` takes the circular mean.
    """
    pts = _points(points)
    step = np.roll(pts, -1, axis=0) - pts
    normal = np.mod(np.degrees(np.arctan2(step[:, 1], step[:, 0])) + 90.0 + ref_angle, 360.0)
    shifts = range(-window, window + 1)
    if not circular:
        return sum(np.roll(normal, -s) for s in shifts) / len(shifts)
    rad = np.radians(normal)
    sin, cos = (sum(np.roll(f(rad), -s) for s in shifts) for f in (np.sin, np.cos))
    return np.mod(np.degrees(np.arctan2(sin, cos)), 360.0)


def angle_histogram(angles: np.ndarray, bins: int = 8) -> np.ndarray:
    """Counts of ``angles`` (degrees) in ``bins`` equal bins over [0, 360)."""
    index = np.clip(np.floor(np.mod(angles, 360.0) / (360.0 / bins)).astype(np.int64), 0, bins - 1)
    return np.bincount(index, minlength=bins).astype(np.float64)


def bending_energy(theta: np.ndarray) -> float:
    """(1/N) Σ_i (θ_{i+1} − θ_i)², wrapping θ_N ≡ θ_0, in degrees² (no unwrapping)."""
    return float(np.mean((np.roll(theta, -1) - theta) ** 2))


def resample_closed(points: np.ndarray, n: int = 1024, *, integer: bool = True) -> np.ndarray:
    """``n`` points equally spaced in arc length along the closed polygon ``points``, from ``points[0]``.

    With ``integer`` the coordinates are rounded to the nearest pixel (stored as integer points).
    """
    pts = _points(points).astype(np.float64)
    closed = np.vstack([pts, pts[:1]])
    arc = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(closed, axis=0).T))])
    if arc[-1] <= 0:
        raise ValueError("contour has zero length")
    target = np.arange(n) * (arc[-1] / n)
    out = np.stack([np.interp(target, arc, closed[:, 0]), np.interp(target, arc, closed[:, 1])], axis=1)
    return np.rint(out) if integer else out


def fourier_ccs(signal: np.ndarray, count: int = 15) -> np.ndarray:
    """The first ``count`` values of the real DFT of ``signal`` packed as OpenCV's CCS:
    [Re X0, Re X1, Im X1, Re X2, Im X2, …] (real and imaginary parts, not magnitudes)."""
    spectrum = np.fft.rfft(np.asarray(signal, dtype=np.float64))
    packed = np.empty(2 * len(spectrum) - 1)
    packed[0] = spectrum[0].real
    packed[1::2], packed[2::2] = spectrum[1:].real, spectrum[1:].imag
    if count > len(packed):
        raise ValueError(f"signal of length {len(signal)} has fewer than {count} CCS values")
    return packed[:count]


@cache
def scaling_function_table(vanishing_moments: int = 4, levels: int = 3) -> np.ndarray:
    """φ of the db-N wavelet sampled at steps of 2^-levels on [0, 2N − 1], by PyWavelets' cascade algorithm
    (``levels`` rounds from the minimum-phase Daubechies low-pass filter)."""
    if vanishing_moments < 1:
        raise ValueError(f"vanishing_moments must be ≥ 1, got {vanishing_moments}")
    phi, _, _ = pywt.Wavelet(f"db{vanishing_moments}").wavefun(level=levels)
    return np.asarray(phi, dtype=np.float64)


def wavelet_encode(signal: np.ndarray, count: int = 15, *, resolution: int = 28,
                   vanishing_moments: int = 4, levels: int = 3) -> np.ndarray:
    """Coefficients of ``signal`` on shifted, dilated db-N scaling functions (the iCub wavelet encoder).

    With f the piecewise-linear interpolant of ``signal`` on x_k = k/(len − 1) (clamped outside [0, 1])
    and φ linearly interpolated from :func:`scaling_function_table`: c_0 = f(0) and, for n ≥ 0,
    c_{n+1} = ∫ (f(x) − f(0)) · R·φ(R·x − n) dx over φ's support, R = ``resolution``.
    The integrand is a product of two piecewise-linear functions; between the merged breakpoints of f
    and every shifted φ it is quadratic, so Simpson's rule on those segments is exact.
    """
    s = np.asarray(signal, dtype=np.float64)
    if s.ndim != 1 or len(s) < 2:
        raise ValueError(f"signal must be 1-D with at least 2 samples, got shape {s.shape}")
    if count < 1 or resolution < 1:
        raise ValueError(f"count and resolution must be ≥ 1, got {count} and {resolution}")
    phi = scaling_function_table(vanishing_moments, levels)
    steps = len(phi) - 1  # φ's knots are u = j / 2^levels, j = 0 … steps
    per_unit = 2**levels
    shifts = np.arange(count - 1)
    x_signal = np.linspace(0.0, 1.0, len(s))
    # φ(R·x − n) has its knots at x = (j + per_unit·n) / (per_unit·R): one grid for every shift n.
    x_phi = np.arange(per_unit * (count - 1) + steps + 1) / (per_unit * resolution)
    knots = np.union1d(x_signal, x_phi)
    mids = 0.5 * (knots[:-1] + knots[1:])
    u_phi = np.arange(len(phi)) / per_unit

    def basis(x: np.ndarray) -> np.ndarray:
        return resolution * np.interp(resolution * x[None, :] - shifts[:, None], u_phi, phi, left=0.0, right=0.0)

    def centred(x: np.ndarray) -> np.ndarray:
        return np.interp(x, x_signal, s) - s[0]

    at_knots = basis(knots) * centred(knots)
    simpson = np.diff(knots) / 6.0 * (at_knots[:, :-1] + 4.0 * basis(mids) * centred(mids) + at_knots[:, 1:])
    return np.concatenate([[s[0]], simpson.sum(axis=1)])


def _points(points: np.ndarray) -> np.ndarray:
    pts = np.asarray(points).reshape(-1, 2)
    if len(pts) < 3:
        raise ValueError(f"a closed contour needs at least 3 points, got {len(pts)}")
    return pts
