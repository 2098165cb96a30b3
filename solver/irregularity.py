"""Track irregularity excitation, docs/model.md §6: FRA spectra, the short-wave spectrum, random samples and
measured profiles.

Spectra
-------
* :func:`fra_spectra` — the American (FRA) spectra of classes 1–6 for the vertical profile, alignment,
  cross-level and gauge, one-sided, ``Ω`` in rad/m, returned in m²/(rad/m) (docs/model.md §6, ``k = 0.25``).
* :func:`short_wave_spectrum` — ``S(f) = 0.036 f^−3.15`` mm²/(1/m) (``f = 1/λ`` in 1/m), returned in
  m²/(1/m), for wavelengths 0.01–1 m.

One-sided means ``σ² = ∫ S dΩ`` over positive ``Ω`` only.  A density per rad/m converts to one per
cycle/m (1/m) by ``S_f(f) = 2π S_Ω(2π f)``; both give the same variance.

Sign conventions (used by every function of this module)
--------------------------------------------------------
* ``x`` (m) is the distance along the track in the running direction.
* ``z`` (m) is **positive downwards into the rail**: a positive value is a dip of the rail top, so the
  wheel–rail compression of docs/model.md §4 is ``δZ = z_wheel − z_rail − z_irregularity`` with all ``z`` down.
* ``y`` (m) is **positive to the right looking forward** (in the running direction).
* The rails are built from the four FRA components with the left rail taking the first sign::

      z_L = z_v + z_c / 2      z_R = z_v − z_c / 2
      y_L = y_a + y_g / 2      y_R = y_a − y_g / 2

  so ``z_c = z_L − z_R`` (positive: the left rail lies lower than the right) and ``y_g = y_L − y_R``
  (positive: the left rail has moved right and the right rail left, i.e. the gauge is *narrower* by
  ``y_g``; the gauge widening is ``y_R − y_L = −y_g``).  For a zero-mean random sample the sign of ``z_c``
  and ``y_g`` is immaterial, for a measured profile it is not.

Short-wave component
--------------------
The short-wave (0.01–1 m, rail-head roughness and corrugation) sample is added to the vertical profile
of *both* rails, **sampled independently for each rail**: roughness at these wavelengths is produced on
each rail head separately (grinding, welds, corrugation) and is not correlated across the 1.5 m between
the rails, and the CARS spectrum is a single-rail spectrum.  Sampling it identically would make every
short-wave dip a pure bounce input with no roll and would double the coherent input to the slab.  As a
consequence ``z_L − z_R`` contains, besides ``z_c``, the difference of two independent short-wave samples,
whose variance is ``2 ∫ S_sw df``.  Lateral channels receive no short-wave part.

Sampling
--------
:func:`random_irregularity` builds each channel by the trigonometric series
``z(x) = Σ_m A_m cos(Ω_m x + φ_m)`` evaluated by an inverse real FFT.  The harmonics are the multiples
``Ω_m = m ΔΩ`` of ``ΔΩ = 2π / P`` with ``P = N dx`` the period of the FFT grid (``N`` samples; ``P`` is
at least the record length and at least four times the longest wavelength), so the realisation never
repeats within the record and the spectrum is resolved with a spacing set by the record length.  The
phases ``φ_m`` are uniform on ``[0, 2π)`` from ``numpy.random.default_rng(seed)``; the amplitudes are
deterministic, ``A_m = sqrt(2 ∫_{bin m ∩ band} S dΩ)`` (bin ``m`` is ``[Ω_m − ΔΩ/2, Ω_m + ΔΩ/2]``, the
integral by the midpoint rule), so that when ``P`` equals the record length the sample variance over the
record equals ``∫ S dΩ`` over the band up to the midpoint-rule error (Parseval), for every seed.
Each of the six channels (vertical, alignment, cross-level, gauge, short-wave left, short-wave right) has
its own child generator spawned from the seed, so switching the short-wave part on or off leaves the
long-wave part of a sample unchanged.

Contact filter
--------------
A wheel does not follow the rail head point by point: it touches it over the Hertzian contact ellipse
(semi-axes ``a`` along the track and ``b`` across it, about 6 × 5 mm for the metro car's static load), so
waves not much longer than the patch are averaged out.  The *geometric* contact filter of rolling-noise
models (Remington 1987; Thompson, *Railway Noise and Vibration*, 2009, §5.5; Ford & Thompson 2006)
replaces the profile by its mean over the patch.  For a profile that varies along the track only (one line
of data, taken as fully correlated across the patch width) the mean of ``e^{ikx}`` over the ellipse is,
with ``u = x/a`` and the chord ``2b sqrt(1 − u²)``,

    H(k) = (1 / (π a b)) ∫ 2b sqrt(1 − x²/a²) e^{ikx} dx = (2/π) ∫_{−1}^{1} sqrt(1 − u²) cos(k a u) du
         = 2 J₁(k a) / (k a)

(Poisson's integral for J₁): independent of ``b``, ``1 − (ka)²/8`` for long waves, first zero at
``ka = 3.832`` (λ = 1.64 a) and an envelope ``|H|² → 8 / (π (ka)³)`` for short ones.  The filtered
profile has the PSD ``|H(k)|² S(k)``.  :func:`contact_filtered` applies it to the vertical profiles of
any :class:`TrackIrregularity` (lateral channels are rail positions, not surface heights, and hold only
waves ≥ 1 m, where ``H > 0.9995``); :func:`contact_filter_gain` is the transfer function.

Nothing in this module holds state: the class parameters are read from ``data/defaults.json`` on demand
and every result is a new immutable object.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .defaults import section, value

__all__ = [
    "CONTACT_FILTERS",
    "DEFAULT_FADE_IN",
    "DEFAULT_SEED",
    "FRAParameters",
    "FRASpectra",
    "RailIrregularity",
    "TrackIrregularity",
    "contact_filter_gain",
    "contact_filtered",
    "fade_in_window",
    "fra_parameters",
    "fra_spectra",
    "profile_irregularity",
    "random_irregularity",
    "short_wave_spectrum",
]

_CM2_TO_M2 = 1.0e-4  # cm² → m²
_MM2_TO_M2 = 1.0e-6  # mm² → m²

SHORT_WAVE_COEFFICIENT_MM2 = 0.036
"""Coefficient of the short-wave spectrum, mm²/(1/m) at f = 1 1/m (docs/model.md §6)."""
SHORT_WAVE_EXPONENT = -3.15
"""Exponent of the short-wave spectrum ``S(f) ∝ f^−3.15`` (docs/model.md §6)."""

DEFAULT_SEED: int = value("irregularity", "seed")
"""Default seed of :func:`random_irregularity` (defaults.json ``irregularity.seed``)."""

DEFAULT_FADE_IN = (0.1, 0.1)
"""defaults.json ``irregularity.fade_in``: zero the first 10 % of the run, ramp over the next 10 %."""

START_RAMP_LENGTH = 3.0
"""The length (m) over which a run fades the irregularity in from the leading wheelset's start
(:func:`solver.simulation.simulate`), so that every wheel starts on a smooth track."""

MIN_POINTS_PER_WAVELENGTH = 4
"""The sample spacing must give at least this many points per shortest wavelength."""

CONTACT_FILTERS = ("none", "hertz")
"""Values of the irregularity's ``contact_filter`` option: none, or the geometric filter of the Hertz patch."""

_FILTER_MAX_POINTS = 2**22
"""Largest uniform grid :func:`contact_filtered` resamples a profile on (≈ 4 M points, 32 MB a channel)."""

_FloatArray = NDArray[np.float64]


# --------------------------------------------------------------------------------------------- spectra


@dataclass(frozen=True)
class FRAParameters:
    """Parameters of one FRA track class, in SI units.

    Attributes
    ----------
    track_class : int
        FRA class, 1 (worst) … 6 (best).
    A_v, A_a, A_g : float
        Roughness coefficients of the vertical profile, alignment and gauge in m²·rad/m.
        ``A_g = A_a`` for every class (equal to ``A_v`` as well for class 6).
    Omega_s, Omega_c : float
        Cut-off wavenumbers in rad/m.
    k : float
        Safety factor, 0.25 (dimensionless).
    """

    track_class: int
    A_v: float
    A_a: float
    A_g: float
    Omega_s: float
    Omega_c: float
    k: float


class FRASpectra(NamedTuple):
    """One-sided FRA spectral densities in m²/(rad/m), each shaped like the ``Omega`` they were computed at."""

    vertical: _FloatArray
    """Vertical profile ``S_v``."""
    alignment: _FloatArray
    """Alignment ``S_a``."""
    cross_level: _FloatArray
    """Cross-level ``S_c`` (of ``z_c = z_L − z_R``, a length, not an angle)."""
    gauge: _FloatArray
    """Gauge ``S_g`` (of ``y_g = y_L − y_R``)."""


def _irregularity_defaults() -> dict:
    return section("irregularity")


def fra_parameters(class_: int) -> FRAParameters:
    """Return the FRA parameters of a track class from ``data/defaults.json``, converted to SI.

    Parameters
    ----------
    class_ : int
        FRA track class 1–6.  Class 6 uses the top-level ``Av, Aa, Omega_s, Omega_c`` entries, class 5
        ``class5_for_reference`` and classes 1–4 ``classes1to4_for_reference`` (``[A_v, A_a, Ω_s, Ω_c]``
        in cm²·rad/m and rad/m).

    Returns
    -------
    FRAParameters
        ``A`` in m²·rad/m (cm² × 1e-4), ``Ω`` in rad/m.  docs/model.md §6 writes the gauge spectrum with its own
        ``A_g`` but tabulates none; here ``A_g = A_a`` for all classes (for class 6 ``A_a = A_v``, so
        ``A_g = A_a = A_v`` there as docs/model.md states).

    Raises
    ------
    ValueError
        If ``class_`` is not an integer 1–6.
    """
    if isinstance(class_, bool) or not isinstance(class_, int | np.integer) or not 1 <= int(class_) <= 6:
        raise ValueError(f"FRA track class must be an integer 1-6, got {class_!r}")
    c = int(class_)
    d = _irregularity_defaults()
    k = float(d["k"]["value"])
    if c == 6:
        a_v = float(d["Av"]["value"])
        a_a = float(d["Aa"]["value"])
        omega_s = float(d["Omega_s"]["value"])
        omega_c = float(d["Omega_c"]["value"])
    elif c == 5:
        p = d["class5_for_reference"]["value"]
        a_v, a_a = p["Av_cm2"] * _CM2_TO_M2, p["Aa_cm2"] * _CM2_TO_M2
        omega_s, omega_c = float(p["Omega_s"]), float(p["Omega_c"])
    else:
        av_cm2, aa_cm2, omega_s, omega_c = (float(v) for v in d["classes1to4_for_reference"]["value"][str(c)])
        a_v, a_a = av_cm2 * _CM2_TO_M2, aa_cm2 * _CM2_TO_M2
    return FRAParameters(track_class=c, A_v=a_v, A_a=a_a, A_g=a_a, Omega_s=omega_s, Omega_c=omega_c, k=k)


def _positive_finite(values: ArrayLike, name: str) -> _FloatArray:
    arr = np.asarray(values, dtype=float)
    bad = ~(np.isfinite(arr) & (arr > 0))
    if np.any(bad):
        first = int(np.flatnonzero(bad.ravel())[0])
        raise ValueError(f"{name} must be finite and > 0; entry {first} is {arr.ravel()[first]!r}")
    return arr


def fra_spectra(class_: int | FRAParameters, Omega: ArrayLike) -> FRASpectra:  # noqa: N803 (the model's symbol)
    """Evaluate the one-sided FRA spectra of docs/model.md §6.

    ``S_v = k A_v Ω_c² / (Ω² (Ω² + Ω_c²))``, ``S_a = k A_a Ω_c² / (Ω² (Ω² + Ω_c²))``,
    ``S_c = 4 k A_v Ω_c² / ((Ω² + Ω_c²)(Ω² + Ω_s²))``, ``S_g = 4 k A_g Ω_c² / ((Ω² + Ω_c²)(Ω² + Ω_s²))``.

    Parameters
    ----------
    class_ : int or FRAParameters
        FRA class 1–6 (parameters from :func:`fra_parameters`, with ``A_g = A_a``), or explicit
        parameters.
    Omega : array_like
        Spatial angular frequency ``Ω = 2π/λ`` in rad/m, any shape, every entry finite and > 0.

    Returns
    -------
    FRASpectra
        ``(vertical, alignment, cross_level, gauge)`` in m²/(rad/m), each of the shape of ``Omega``.

    Raises
    ------
    ValueError
        For an unknown class or an ``Omega`` entry that is not finite and positive.
    """
    p = class_ if isinstance(class_, FRAParameters) else fra_parameters(class_)
    om2 = _positive_finite(Omega, "Omega") ** 2
    oc2 = p.Omega_c**2
    long_wave = p.k * oc2 / (om2 * (om2 + oc2))
    level = 4.0 * p.k * oc2 / ((om2 + oc2) * (om2 + p.Omega_s**2))
    return FRASpectra(
        vertical=p.A_v * long_wave,
        alignment=p.A_a * long_wave,
        cross_level=p.A_v * level,
        gauge=p.A_g * level,
    )


def short_wave_spectrum(f: ArrayLike) -> _FloatArray:
    """Evaluate the short-wave spectrum ``S(f) = 0.036 f^−3.15`` mm²/(1/m) in SI units.

    Parameters
    ----------
    f : array_like
        Spatial frequency ``f = 1/λ`` in 1/m (cycles per metre), any shape, finite and > 0.  The
        spectrum is meant for wavelengths 0.01–1 m, i.e. ``f`` = 1–100 1/m (not enforced here).

    Returns
    -------
    numpy.ndarray
        One-sided density in m²/(1/m), of the shape of ``f`` (``3.6e-8 f^−3.15``).  Per rad/m it would
        be this divided by 2π, at ``Ω = 2π f``.

    Raises
    ------
    ValueError
        For an ``f`` entry that is not finite and positive.
    """
    freq = _positive_finite(f, "f")
    return SHORT_WAVE_COEFFICIENT_MM2 * _MM2_TO_M2 * freq**SHORT_WAVE_EXPONENT


# ------------------------------------------------------------------------------------- the container


class RailIrregularity(NamedTuple):
    """Irregularity of both rails at a set of positions, each array shaped like the positions, in m
    (or m/m for slopes).  Signs: ``z`` down, ``y`` to the right (module docstring)."""

    z_left: _FloatArray
    z_right: _FloatArray
    y_left: _FloatArray
    y_right: _FloatArray


_CHANNELS = ("z_left", "z_right", "y_left", "y_right")


def _validated_profile(
    x: ArrayLike, z_left: ArrayLike, z_right: ArrayLike, y_left: ArrayLike, y_right: ArrayLike
) -> tuple[_FloatArray, ...]:
    arrays = {"x": x, "z_left": z_left, "z_right": z_right, "y_left": y_left, "y_right": y_right}
    out: dict[str, _FloatArray] = {}
    for name, values in arrays.items():
        try:
            arr = np.array(values, dtype=float)  # a private copy
        except (TypeError, ValueError) as exc:
            raise ValueError(f"{name} must be a 1-D array of numbers: {exc}") from None
        if arr.ndim != 1:
            raise ValueError(f"{name} must be 1-D, got shape {arr.shape}")
        out[name] = arr
    n = out["x"].size
    if n < 2:
        raise ValueError(f"x must have at least 2 points, got {n}")
    for name, arr in out.items():
        if arr.size != n:
            raise ValueError(f"{name} has {arr.size} points but x has {n}; all arrays must have equal lengths")
    for name, arr in out.items():
        bad = ~np.isfinite(arr)
        if np.any(bad):
            i = int(np.flatnonzero(bad)[0])
            raise ValueError(f"{name} must be finite; index {i} is {arr[i]!r}")
    xs = out["x"]
    step_bad = np.diff(xs) <= 0
    if np.any(step_bad):
        i = int(np.flatnonzero(step_bad)[0]) + 1
        raise ValueError(
            f"x must be strictly increasing; index {i} ({xs[i]!r}) does not exceed index {i - 1} ({xs[i - 1]!r})"
        )
    for arr in out.values():
        arr.setflags(write=False)
    return tuple(out[name] for name in ("x", *_CHANNELS))


@dataclass(frozen=True, eq=False)
class TrackIrregularity:
    """An irregularity profile of both rails sampled at positions ``x``.

    All arrays have shape ``(n,)`` with ``n ≥ 2``, are finite and read-only; ``x`` (m) is strictly
    increasing.  ``z_left, z_right`` (m) are positive downwards (a dip), ``y_left, y_right`` (m) positive
    to the right looking forward (module docstring).  The constructor validates and copies its inputs
    (same checks as :func:`profile_irregularity`).

    Between samples the profile is interpolated linearly; outside ``[x[0], x[-1]]`` it is zero (a smooth
    track), with no error.  Note that a profile whose end values are not zero then steps at the ends;
    use a fade-in (:func:`random_irregularity`) or start and stop the run inside the record.
    """

    x: _FloatArray
    z_left: _FloatArray
    z_right: _FloatArray
    y_left: _FloatArray
    y_right: _FloatArray

    def __post_init__(self) -> None:
        validated = _validated_profile(self.x, self.z_left, self.z_right, self.y_left, self.y_right)
        for name, arr in zip(("x", *_CHANNELS), validated, strict=True):
            object.__setattr__(self, name, arr)

    @classmethod
    def none(cls) -> TrackIrregularity:
        """Return the zero irregularity (a perfectly smooth track): ``at`` and ``slope_at`` give zeros."""
        zeros = np.zeros(2)
        return cls(x=np.array([0.0, 1.0]), z_left=zeros, z_right=zeros, y_left=zeros, y_right=zeros)

    @property
    def length(self) -> float:
        """Length ``x[-1] − x[0]`` of the record in m."""
        return float(self.x[-1] - self.x[0])

    def _locate(self, positions: ArrayLike) -> tuple[_FloatArray, NDArray[np.intp], NDArray[np.bool_]]:
        q = np.asarray(positions, dtype=float)
        xs = self.x
        # Interval i holds xs[i] ≤ q < xs[i+1]; the last node belongs to the last interval.
        i = np.searchsorted(xs, q, side="right") - 1
        inside = (q >= xs[0]) & (q <= xs[-1])
        i = np.clip(i, 0, xs.size - 2)
        return q, i, inside

    def at(self, positions: ArrayLike) -> RailIrregularity:
        """Interpolate the four channels linearly at arbitrary positions.

        Parameters
        ----------
        positions : array_like
            Positions along the track in m, any shape (e.g. ``(n_wheels,)``: each wheelset meets the
            profile at its own position, ``x_lead − distance to the leading wheelset``).

        Returns
        -------
        RailIrregularity
            ``(z_left, z_right, y_left, y_right)`` in m, each of the shape of ``positions``; zero outside
            ``[x[0], x[-1]]`` and for non-finite positions.
        """
        q, i, inside = self._locate(positions)
        x0 = self.x[i]
        t = (q - x0) / (self.x[i + 1] - x0)
        values = []
        for name in _CHANNELS:
            ch = getattr(self, name)
            v = ch[i] + t * (ch[i + 1] - ch[i])
            values.append(np.where(inside, v, 0.0))
        return RailIrregularity(*values)

    def slope_at(self, positions: ArrayLike) -> RailIrregularity:
        """Return the slopes ``d/dx`` of the four channels (of the linear interpolant) at positions.

        Multiply by the speed to obtain the rate of change seen by a wheel, ``dz/dt = v dz/dx``.

        Parameters
        ----------
        positions : array_like
            Positions along the track in m, any shape.

        Returns
        -------
        RailIrregularity
            Slopes in m/m, each of the shape of ``positions``: the slope of the interval
            ``[x[i], x[i+1])`` holding the position (the right-hand interval at a node, the last interval
            at ``x[-1]``); zero outside ``[x[0], x[-1]]``.
        """
        q, i, inside = self._locate(positions)
        dx = self.x[i + 1] - self.x[i]
        values = []
        for name in _CHANNELS:
            ch = getattr(self, name)
            values.append(np.where(inside, (ch[i + 1] - ch[i]) / dx, 0.0))
        return RailIrregularity(*values)


def profile_irregularity(
    x: ArrayLike, z_left: ArrayLike, z_right: ArrayLike, y_left: ArrayLike, y_right: ArrayLike
) -> TrackIrregularity:
    """Build a :class:`TrackIrregularity` from a user-supplied (measured) profile.

    Parameters
    ----------
    x : array_like, shape (n,)
        Positions in m, strictly increasing, ``n ≥ 2`` (need not be uniformly spaced).
    z_left, z_right : array_like, shape (n,)
        Vertical irregularity of the left and right rails in m, **positive downwards** (a dip).
    y_left, y_right : array_like, shape (n,)
        Lateral irregularity of the left and right rails in m, **positive to the right looking forward**.

    Returns
    -------
    TrackIrregularity
        With float copies of the inputs (read-only).

    Raises
    ------
    ValueError
        Naming the offending array and, where it applies, the index of the first offence: an array that
        is not 1-D, fewer than 2 points, unequal lengths, a non-finite value, or an ``x`` that does not
        strictly increase.
    """
    return TrackIrregularity(x=x, z_left=z_left, z_right=z_right, y_left=y_left, y_right=y_right)


# ------------------------------------------------------------------------------------------- sampling


def fade_in_window(x: ArrayLike, zero_length: float, ramp_length: float) -> _FloatArray:
    """Return the fade-in window: 0 on ``x < zero_length``, a half-cosine ramp to 1, then 1.

    Parameters
    ----------
    x : array_like
        Distances from the start of the record in m, any shape.
    zero_length, ramp_length : float
        Lengths in m of the zeroed part and of the ramp that follows it (both ≥ 0).

    Returns
    -------
    numpy.ndarray
        Window values in [0, 1], of the shape of ``x``.  The ramp ``(1 − cos(π s))/2`` with
        ``s = (x − zero_length)/ramp_length`` has a continuous slope at both ends, so the wheel sees no
        step in ``v dz/dx`` where the ramp starts.
    """
    s = np.asarray(x, dtype=float) - zero_length
    if ramp_length <= 0:
        return np.where(s >= 0, 1.0, 0.0)
    s = np.clip(s / ramp_length, 0.0, 1.0)
    return 0.5 * (1.0 - np.cos(np.pi * s))


def _band_amplitudes(
    density: Callable[[_FloatArray], _FloatArray], n_fft: int, dx: float, f_lo: float, f_hi: float
) -> tuple[NDArray[np.intp], _FloatArray]:
    """Harmonic indices ``m`` and amplitudes ``A_m`` (m) of a one-sided density per 1/m on ``[f_lo, f_hi]``.

    Bin ``m`` spans ``[(m − ½) df, (m + ½) df]`` with ``df = 1/(n_fft dx)``; its share of the band
    variance is the midpoint rule on the bin's intersection with the band, and ``A_m² / 2`` equals it.
    """
    df = 1.0 / (n_fft * dx)
    m_lo = max(1, math.floor(f_lo / df + 0.5))
    m_hi = min(n_fft // 2 - 1, math.ceil(f_hi / df - 0.5))  # the Nyquist bin is never used
    m = np.arange(m_lo, m_hi + 1)
    lo = np.maximum((m - 0.5) * df, f_lo)
    hi = np.minimum((m + 0.5) * df, f_hi)
    keep = hi > lo
    m, lo, hi = m[keep], lo[keep], hi[keep]
    variance = density(0.5 * (lo + hi)) * (hi - lo)
    return m, np.sqrt(2.0 * variance)


def _sample(m: NDArray[np.intp], amplitude: _FloatArray, n_fft: int, rng: np.random.Generator) -> _FloatArray:
    """``Σ A_m cos(2π m n / n_fft + φ_m)`` for ``n = 0 … n_fft−1`` via one inverse real FFT."""
    phase = rng.uniform(0.0, 2.0 * np.pi, size=m.size)
    spectrum = np.zeros(n_fft // 2 + 1, dtype=complex)
    spectrum[m] = 0.5 * n_fft * amplitude * np.exp(1j * phase)
    return np.fft.irfft(spectrum, n=n_fft)


def _check_range(name: str, value: tuple[float, float]) -> tuple[float, float]:
    lo, hi = (float(v) for v in value)
    if not (math.isfinite(lo) and math.isfinite(hi) and 0 < lo < hi):
        raise ValueError(f"{name} must be (min, max) wavelengths in m with 0 < min < max, got {value!r}")
    return lo, hi


def random_irregularity(
    length: float,
    dx: float,
    class_: int | FRAParameters | None = 6,
    short_wave: bool = True,
    seed: int | None = DEFAULT_SEED,
    wavelength_range: tuple[float, float] = (1.0, 30.0),
    short_wave_range: tuple[float, float] = (0.01, 1.0),
    fade_in: tuple[float, float] | None = None,
) -> TrackIrregularity:
    """Sample a random track irregularity from the FRA and short-wave spectra (docs/model.md §6).

    Parameters
    ----------
    length : float
        Record length in m; the samples are ``x = 0, dx, 2dx, …`` up to ``length`` (inclusive when
        ``length`` is a multiple of ``dx``).
    dx : float
        Sample spacing in m.  Must give at least 4 points per shortest wavelength, ``dx ≤ λ_min / 4``,
        where ``λ_min`` is ``short_wave_range[0]`` when the short-wave part is on (0.0025 m by default)
        and ``wavelength_range[0]`` otherwise (0.25 m by default).
    class_ : int, FRAParameters or None
        FRA class 1–6 (6 = best track) of the long-wave part, or ``None`` for no long-wave part.
    short_wave : bool
        Add the short-wave spectrum, independently sampled for each rail, to both vertical profiles.
    seed : int or None
        Seed of ``numpy.random.default_rng``; the same seed gives the same sample.  ``None`` draws fresh
        entropy (not reproducible).
    wavelength_range : (float, float)
        ``(λ_min, λ_max)`` of the FRA part in m; the band is ``[2π/λ_max, 2π/λ_min]`` rad/m.
    short_wave_range : (float, float)
        ``(λ_min, λ_max)`` of the short-wave part in m; the band is ``[1/λ_max, 1/λ_min]`` 1/m.
    fade_in : (float, float) or None
        ``(zero_fraction, ramp_fraction)`` of the record: all channels are zeroed over the first
        ``zero_fraction × length`` and ramped in (half-cosine, :func:`fade_in_window`) over the next
        ``ramp_fraction × length``.  :data:`DEFAULT_FADE_IN` = (0.1, 0.1) is defaults.json's choice.
        ``None`` (default) leaves the sample untouched, so its variance equals ``∫ S``.

    Returns
    -------
    TrackIrregularity
        Channels of shape ``(n,)``: ``z_L,R = z_v ± z_c/2 (+ short wave of that rail)``,
        ``y_L,R = y_a ± y_g/2`` in m (``z`` down, ``y`` to the right; module docstring).

    Raises
    ------
    ValueError
        For a non-positive ``length`` or ``dx``, a ``dx`` that does not give 4 points per shortest
        wavelength, inconsistent wavelength ranges, an unknown class, or a bad ``fade_in``.

    Notes
    -----
    The FFT grid has ``N = max(n, ⌈4 λ_max / dx⌉)`` points (``λ_max`` the longest wavelength sampled),
    so its period ``P = N dx`` is at least the record and at least four times ``λ_max``.  With records
    of ``≥ 4 λ_max`` (120 m by default) ``P`` is the record length plus one ``dx``, the series is exactly
    orthogonal on the samples, and the sample variance of each channel equals ``∫ S`` over the band up to
    the midpoint-rule error (class 6: 0.6 % low at 120 m, 0.1 % at
    300 m, 0.01 % at 1 km).  Shorter records are a window of a longer realisation, and
    their variance scatters around ``∫ S``.
    """
    length, dx = float(length), float(dx)
    if not (math.isfinite(length) and length > 0):
        raise ValueError(f"length must be finite and > 0 m, got {length!r}")
    if not (math.isfinite(dx) and 0 < dx < length):
        raise ValueError(f"dx must be finite with 0 < dx < length ({length} m), got {dx!r}")
    long_lo, long_hi = _check_range("wavelength_range", wavelength_range)
    short_lo, short_hi = _check_range("short_wave_range", short_wave_range)
    params = None if class_ is None else class_ if isinstance(class_, FRAParameters) else fra_parameters(class_)

    bands = []
    if params is not None:
        bands.append(("wavelength_range", long_lo, long_hi))
    if short_wave:
        bands.append(("short_wave_range", short_lo, short_hi))
    for name, lam_min, _ in bands:
        if dx * MIN_POINTS_PER_WAVELENGTH > lam_min * (1.0 + 1e-9):
            raise ValueError(
                f"dx = {dx} m gives {lam_min / dx:.3g} points per shortest wavelength {lam_min} m of "
                f"{name}; at least {MIN_POINTS_PER_WAVELENGTH} are needed, so dx must be <= "
                f"{lam_min / MIN_POINTS_PER_WAVELENGTH} m"
            )
    if fade_in is not None:
        zero_frac, ramp_frac = (float(v) for v in fade_in)
        if not (0 <= zero_frac and 0 <= ramp_frac and zero_frac + ramp_frac <= 1):
            raise ValueError(f"fade_in must be (zero_fraction, ramp_fraction) >= 0 with sum <= 1, got {fade_in!r}")

    n = int(math.floor(length / dx + 1e-9)) + 1
    x = dx * np.arange(n)
    lam_max = max((hi for _, _, hi in bands), default=0.0)
    n_fft = max(n, math.ceil(MIN_POINTS_PER_WAVELENGTH * lam_max / dx))

    # Child streams in a fixed order: vertical, alignment, cross-level, gauge, short-wave left, right.
    streams = np.random.default_rng(seed).spawn(6)
    zeros = np.zeros(n)
    z_v = y_a = z_c = y_g = sw_left = sw_right = zeros
    if params is not None:
        f_lo, f_hi = 1.0 / long_hi, 1.0 / long_lo
        two_pi = 2.0 * np.pi

        def per_cycle(index: int) -> Callable[[_FloatArray], _FloatArray]:
            return lambda f: two_pi * fra_spectra(params, two_pi * f)[index]

        z_v, y_a, z_c, y_g = (
            _sample(*_band_amplitudes(per_cycle(c), n_fft, dx, f_lo, f_hi), n_fft, streams[c])[:n] for c in range(4)
        )
    if short_wave:
        m, amp = _band_amplitudes(short_wave_spectrum, n_fft, dx, 1.0 / short_hi, 1.0 / short_lo)
        sw_left = _sample(m, amp, n_fft, streams[4])[:n]
        sw_right = _sample(m, amp, n_fft, streams[5])[:n]

    z_left = z_v + 0.5 * z_c + sw_left
    z_right = z_v - 0.5 * z_c + sw_right
    y_left = y_a + 0.5 * y_g
    y_right = y_a - 0.5 * y_g
    if fade_in is not None:
        window = fade_in_window(x, zero_frac * length, ramp_frac * length)
        z_left, z_right, y_left, y_right = (window * a for a in (z_left, z_right, y_left, y_right))
    return TrackIrregularity(x=x, z_left=z_left, z_right=z_right, y_left=y_left, y_right=y_right)


# -------------------------------------------------------------------------------------- contact filter


def contact_filter_gain(wavenumber: ArrayLike, semi_axis: float) -> _FloatArray:
    """Transfer function ``H(k) = 2 J₁(k a) / (k a)`` of the geometric contact filter (module docstring).

    Parameters
    ----------
    wavenumber : array_like
        Wavenumber ``k = 2π/λ`` in rad/m, any shape (≥ 0; the sign does not matter, ``H`` is even).
    semi_axis : float
        Semi-axis ``a`` of the contact ellipse along the track, m (> 0).

    Returns
    -------
    numpy.ndarray
        Real, signed gain of the shape of ``wavenumber``: 1 at ``k = 0``, negative between its first two
        zeros (``ka`` = 3.832 and 7.016), so it also flips the phase of the waves there.

    Examples
    --------
    A 6 mm contact patch keeps long waves, removes the wave whose ``ka`` is J₁'s first zero, and halves a
    wave near ``ka = 2.2``:

    >>> a = 0.006
    >>> [round(float(g), 4) for g in contact_filter_gain([0.0, 3.8317 / a], a)]
    [1.0, 0.0]
    >>> bool(0.45 < contact_filter_gain(2.2 / a, a) < 0.55)
    True
    """
    from scipy.special import j1  # here: SciPy (0.3 s to import) loads only with the contact filter

    a = float(semi_axis)
    if not (math.isfinite(a) and a > 0):
        raise ValueError(f"semi_axis must be finite and > 0 m, got {semi_axis!r}")
    ka = np.abs(np.asarray(wavenumber, dtype=float)) * a
    small = ka < 1e-4
    safe = np.where(small, 1.0, ka)
    # Below ka = 1e-4 the series 1 − (ka)²/8 is exact to double precision and avoids 0/0.
    return np.where(small, 1.0 - ka**2 / 8.0, 2.0 * j1(safe) / safe)


def contact_filtered(irregularity: TrackIrregularity, semi_axis: float) -> TrackIrregularity:
    """Average the vertical profiles over the contact patch: multiply their spectrum by ``H(k)``.

    Parameters
    ----------
    irregularity : TrackIrregularity
        The profile the wheels would follow point by point (outside its record it is zero, as always).
    semi_axis : float
        Semi-axis ``a`` of the contact ellipse along the track, m (> 0); e.g.
        ``ContactParameters().semi_axes(vehicle.static_wheel_load)[0]``.

    Returns
    -------
    TrackIrregularity
        On the same positions when ``x`` is uniform; otherwise on a uniform grid over the same record with
        the smallest spacing of ``x`` (but not below ``length / 2²²``), the profile linearly interpolated
        onto it first.
        ``z_left, z_right`` are filtered, ``y_left, y_right`` copied.  The filter is a convolution with
        the patch's chord weighting (support ``|s| ≤ a``) applied by FFT on a zero-padded grid, so the
        ends blend with the smooth track beyond them and no wave wraps around.
    """
    a = float(semi_axis)
    if not (math.isfinite(a) and a > 0):
        raise ValueError(f"semi_axis must be finite and > 0 m, got {semi_axis!r}")
    x = irregularity.x
    steps = np.diff(x)
    h = max(float(steps.min()), irregularity.length / (_FILTER_MAX_POINTS - 1))
    if float(steps.min()) == h and np.ptp(steps) <= 1e-6 * h:
        grid, rails = x, irregularity
    else:
        grid = x[0] + h * np.arange(int(math.floor(irregularity.length / h + 1e-9)) + 1)
        rails = irregularity.at(grid)
    n = grid.size
    # The kernel reaches a/h samples either side; the pad keeps the circular convolution linear.
    n_fft = _fast_real_fft_length(n + 8 * math.ceil(a / h) + 16)
    gain = contact_filter_gain(2.0 * np.pi * np.fft.rfftfreq(n_fft, h), a)
    z_left, z_right = (np.fft.irfft(np.fft.rfft(z, n_fft) * gain, n_fft)[:n] for z in (rails.z_left, rails.z_right))
    return TrackIrregularity(x=grid, z_left=z_left, z_right=z_right, y_left=rails.y_left, y_right=rails.y_right)


def _fast_real_fft_length(n: int) -> int:
    """The smallest ``2^i 3^j 5^k ≥ n`` (``n ≥ 1``): a fast length of a real FFT, the one that
    ``scipy.fft.next_fast_len(n, real=True)`` gives, without importing scipy.fft (15 ms of a process).

    >>> [_fast_real_fft_length(n) for n in (1, 7, 11, 97, 1001)]
    [1, 8, 12, 100, 1024]
    """
    best = 1 << (n - 1).bit_length()  # the power of two
    p5 = 1
    while p5 < best:
        p35 = p5
        while p35 < best:
            best = min(best, p35 << (-(-n // p35) - 1).bit_length())  # p35 times the power of two reaching n
            p35 *= 3
        p5 *= 5
    return best
