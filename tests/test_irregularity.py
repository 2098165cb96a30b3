"""Track irregularity (docs/model.md §6) against truth: the spectra evaluated by hand, the band variance ∫S from
SciPy's quadrature, the PSD estimated by Welch's method, reproducibility, and the profile container."""

import json
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.signal import welch

from solver.irregularity import (
    DEFAULT_FADE_IN,
    TrackIrregularity,
    fra_parameters,
    fra_spectra,
    profile_irregularity,
    random_irregularity,
    short_wave_spectrum,
)

DEFAULTS = json.loads((Path(__file__).parents[1] / "solver" / "data" / "defaults.json").read_text())["irregularity"]
TWO_PI = 2.0 * np.pi
CHANNELS = ("vertical", "alignment", "cross_level", "gauge")


def _components(irr):
    """(z_v, y_a, z_c, y_g) back from the rails: z_L,R = z_v ± z_c/2, y_L,R = y_a ± y_g/2."""
    return (
        0.5 * (irr.z_left + irr.z_right),
        0.5 * (irr.y_left + irr.y_right),
        irr.z_left - irr.z_right,
        irr.y_left - irr.y_right,
    )


def _band_variance_fra(class_, channel, lam_min=1.0, lam_max=30.0):
    p = fra_parameters(class_)
    index = CHANNELS.index(channel)
    value, _ = quad(lambda om: float(fra_spectra(p, om)[index]), TWO_PI / lam_max, TWO_PI / lam_min, limit=200)
    return value


def _band_variance_short(lam_min=0.01, lam_max=1.0):
    value, _ = quad(lambda f: float(short_wave_spectrum(f)), 1.0 / lam_max, 1.0 / lam_min, limit=200)
    return value


# ------------------------------------------------------------------------------------------- spectra


def test_class6_spectra_equal_the_formula_by_hand():
    # defaults.json class 6: A_v = A_a = 3.39e-6 m²·rad/m, Ω_c = 0.8245, Ω_s = 0.438 rad/m, k = 0.25.
    k, a, oc, os_ = 0.25, 3.39e-6, 0.8245, 0.438
    for om in (0.3, 1.0, 4.0):
        long_wave = k * a * oc**2 / (om**2 * (om**2 + oc**2))
        level = 4 * k * a * oc**2 / ((om**2 + oc**2) * (om**2 + os_**2))
        s = fra_spectra(6, om)
        np.testing.assert_allclose([s.vertical, s.alignment, s.cross_level, s.gauge], [long_wave] * 2 + [level] * 2)
    # One number written out: Ω = 1 rad/m, S_v = 0.25·3.39e-6·0.67980/(1·1.67980) = 3.4298e-7 m²/(rad/m).
    np.testing.assert_allclose(fra_spectra(6, 1.0).vertical, 3.4298e-7, rtol=1e-4)


def test_class_parameters_are_converted_from_cm2_and_gauge_uses_alignment():
    p1 = fra_parameters(1)
    np.testing.assert_allclose([p1.A_v, p1.A_a, p1.Omega_s, p1.Omega_c], [1.2107e-4, 3.3634e-4, 0.6046, 0.8245])
    assert p1.A_g == p1.A_a
    p5 = fra_parameters(5)
    np.testing.assert_allclose([p5.A_v, p5.A_a, p5.Omega_s], [0.2095e-4, 0.0762e-4, 0.8209])
    p6 = fra_parameters(6)
    assert p6.A_g == p6.A_a == p6.A_v == 3.39e-6
    with pytest.raises(ValueError, match="class"):
        fra_parameters(7)
    with pytest.raises(ValueError, match="Omega"):
        fra_spectra(6, [1.0, 0.0])


def test_spectra_keep_the_shape_and_short_wave_is_in_si():
    om = np.linspace(0.5, 5.0, 12).reshape(3, 4)
    assert all(s.shape == (3, 4) for s in fra_spectra(3, om))
    # 0.036 mm²/(1/m) at f = 1 1/m is 3.6e-8 m²/(1/m); at f = 10, 3.6e-8 · 10^−3.15.
    np.testing.assert_allclose(short_wave_spectrum([1.0, 10.0]), [3.6e-8, 3.6e-8 * 10**-3.15])


def test_check_values_of_defaults_json_agree_with_the_band_integrals():
    rms_v = np.sqrt(_band_variance_fra(6, "vertical"))
    rms_sw = np.sqrt(_band_variance_short())
    # The check values are given to 4 significant digits: agreement to their rounding.
    assert abs(rms_v / DEFAULTS["check_rms_class6_vertical_1_30m"]["value"] - 1) < 3e-4, rms_v
    assert abs(rms_sw / DEFAULTS["check_rms_short_wave"]["value"] - 1) < 3e-4, rms_sw
    assert DEFAULT_FADE_IN == (0.1, 0.1)  # "zero the first 10% of the run, ramp the next 10%"


# ------------------------------------------------------------------------------------------ variance


@pytest.mark.parametrize("class_", [6, 4])
def test_sample_variance_of_each_channel_equals_the_band_integral(class_):
    for seed in (1, 2, 3):
        irr = random_irregularity(4000.0, 0.25, class_=class_, short_wave=False, seed=seed)
        for channel, sample in zip(CHANNELS, _components(irr), strict=True):
            expected = _band_variance_fra(class_, channel)
            assert abs(np.mean(sample**2) / expected - 1) < 0.02, (class_, seed, channel)
            assert abs(np.var(sample) / expected - 1) < 0.02, (class_, seed, channel)


def test_cross_level_is_the_rail_difference_and_rails_add_up():
    irr = random_irregularity(4000.0, 0.25, short_wave=False, seed=7)
    np.testing.assert_allclose(np.var(irr.z_left - irr.z_right) / _band_variance_fra(6, "cross_level"), 1, atol=0.02)
    # Each rail: var z_v + var z_c / 4 (independent channels), averaged over seeds.
    expected = _band_variance_fra(6, "vertical") + _band_variance_fra(6, "cross_level") / 4
    ratios = [np.var(random_irregularity(4000.0, 0.25, short_wave=False, seed=s).z_left) / expected for s in range(8)]
    assert abs(np.mean(ratios) - 1) < 0.05, ratios


def test_short_wave_variance_and_independence_between_rails():
    with_sw = random_irregularity(200.0, 0.0025, seed=11)
    without = random_irregularity(200.0, 0.0025, short_wave=False, seed=11)
    expected = _band_variance_short()
    sw_left = with_sw.z_left - without.z_left
    sw_right = with_sw.z_right - without.z_right
    for sample in (sw_left, sw_right):
        assert abs(np.var(sample) / expected - 1) < 0.02
    # Lateral channels carry no short wave; the two rails' short waves are independent samples.
    np.testing.assert_array_equal(with_sw.y_left, without.y_left)
    assert abs(np.corrcoef(sw_left, sw_right)[0, 1]) < 0.1
    expected_diff = _band_variance_fra(6, "cross_level") + 2 * expected
    assert abs(np.var(with_sw.z_left - with_sw.z_right) / expected_diff - 1) < 0.05


# --------------------------------------------------------------------------------------------- PSD


def _octave_ratios(sample, dx, nperseg, density_rad, f_lo, n_octaves):
    """Median of (Welch estimate per rad/m) / (spectrum) in each octave from f_lo (1/m)."""
    f, pxx = welch(sample, fs=1.0 / dx, nperseg=nperseg)  # one-sided, per (1/m)
    ratios = []
    for j in range(n_octaves):
        sel = (f >= f_lo * 2**j) & (f < f_lo * 2 ** (j + 1))
        est = pxx[sel] / TWO_PI  # per rad/m at Ω = 2π f
        ratios.append(float(np.median(est / density_rad(TWO_PI * f[sel]))))
    return ratios


@pytest.mark.parametrize("class_", [6, 2])
def test_welch_psd_follows_the_fra_spectra(class_):
    dx = 0.25
    irr = random_irregularity(20000.0, dx, class_=class_, short_wave=False, seed=5)
    p = fra_parameters(class_)
    for index, sample in enumerate(_components(irr)):
        # Central part of the 1–30 m band: f = 1/15 … 1/1.875 1/m, three octaves.
        ratios = _octave_ratios(sample, dx, 2048, lambda om, i=index: fra_spectra(p, om)[i], 1 / 15, 3)
        assert all(0.8 < r < 1.25 for r in ratios), (CHANNELS[index], ratios)


def test_welch_psd_follows_the_short_wave_spectrum():
    dx = 0.0025
    with_sw = random_irregularity(200.0, dx, class_=None, seed=3)
    np.testing.assert_array_equal(with_sw.y_left, 0.0)
    # Per rad/m the short-wave density is S(f)/(2π) at f = Ω/(2π); f = 2 … 32 1/m, four octaves.
    ratios = _octave_ratios(with_sw.z_right, dx, 8192, lambda om: short_wave_spectrum(om / TWO_PI) / TWO_PI, 2.0, 4)
    assert all(0.8 < r < 1.25 for r in ratios), ratios


def test_no_content_outside_the_band():
    dx = 0.25
    irr = random_irregularity(1000.0, dx, short_wave=False, seed=8)
    n = irr.x.size  # the FFT period is n·dx here, so the rfft bins are the harmonics
    f = np.fft.rfftfreq(n, dx)
    for sample in _components(irr):
        power = np.abs(np.fft.rfft(sample)) ** 2
        outside = (f < 1 / 30 - 0.5 / (n * dx)) | (f > 1.0 + 0.5 / (n * dx))
        assert power[outside].max() < 1e-20 * power.max()
        assert power[(f > 1 / 30) & (f < 1.0)].min() > 0


# ----------------------------------------------------------------------------- seeds, dx, fade-in


def test_reproducible_from_the_seed_and_seeds_differ():
    a = random_irregularity(300.0, 0.0025, seed=42)
    b = random_irregularity(300.0, 0.0025, seed=42)
    c = random_irregularity(300.0, 0.0025, seed=43)
    for name in ("z_left", "z_right", "y_left", "y_right"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
        assert np.max(np.abs(getattr(a, name) - getattr(c, name))) > 1e-4
    np.testing.assert_allclose(a.x[[0, -1]], [0.0, 300.0])
    assert a.x.size == 120001


def test_dx_must_resolve_the_shortest_wavelength():
    with pytest.raises(ValueError, match=r"points per shortest wavelength 0.01 m"):
        random_irregularity(100.0, 0.004)  # 2.5 points per 0.01 m
    with pytest.raises(ValueError, match=r"points per shortest wavelength 1.0 m"):
        random_irregularity(100.0, 0.3, short_wave=False)
    random_irregularity(100.0, 0.25, short_wave=False)  # exactly 4 points per 1 m is accepted
    random_irregularity(100.0, 0.0025)


def test_fade_in_zeroes_then_ramps():
    plain = random_irregularity(1000.0, 0.25, short_wave=False, seed=9)
    faded = random_irregularity(1000.0, 0.25, short_wave=False, seed=9, fade_in=DEFAULT_FADE_IN)
    first, ramp, rest = faded.x < 100.0, (faded.x >= 100.0) & (faded.x <= 200.0), faded.x > 200.0
    for name in ("z_left", "z_right", "y_left", "y_right"):
        np.testing.assert_array_equal(getattr(faded, name)[first], 0.0)
        np.testing.assert_array_equal(getattr(faded, name)[rest], getattr(plain, name)[rest])
        mid = np.argmin(np.abs(faded.x - 150.0))
        np.testing.assert_allclose(getattr(faded, name)[mid], 0.5 * getattr(plain, name)[mid])
        assert np.all(np.abs(getattr(faded, name)[ramp]) <= np.abs(getattr(plain, name)[ramp]) + 1e-18)
    with pytest.raises(ValueError, match="fade_in"):
        random_irregularity(1000.0, 0.25, short_wave=False, fade_in=(0.7, 0.5))


# ------------------------------------------------------------------------------------------ profile


def test_profile_validation_names_the_array_and_index():
    x = [0.0, 1.0, 2.0, 3.0, 4.0]
    z = [0.0, 1e-3, -1e-3, 2e-3, 0.0]
    with pytest.raises(ValueError, match=r"z_right.*index 3"):
        profile_irregularity(x, z, [0.0, 0.0, 0.0, np.nan, 0.0], z, z)
    with pytest.raises(ValueError, match=r"y_left.*index 1"):
        profile_irregularity(x, z, z, [0.0, np.inf, 0.0, 0.0, 0.0], z)
    with pytest.raises(ValueError, match=r"x must be strictly increasing; index 2"):
        profile_irregularity([0.0, 1.0, 1.0, 3.0, 4.0], z, z, z, z)
    with pytest.raises(ValueError, match=r"x must be strictly increasing; index 3"):
        profile_irregularity([0.0, 1.0, 2.0, 1.5, 4.0], z, z, z, z)
    with pytest.raises(ValueError, match=r"y_right has 4 points"):
        profile_irregularity(x, z, z, z, z[:4])
    with pytest.raises(ValueError, match=r"at least 2 points"):
        profile_irregularity([0.0], [0.0], [0.0], [0.0], [0.0])
    with pytest.raises(ValueError, match=r"x must be finite; index 0"):
        profile_irregularity([np.nan, 1.0, 2.0, 3.0, 4.0], z, z, z, z)


def test_interpolation_inside_and_outside_the_range():
    irr = profile_irregularity(
        x=[10.0, 11.0, 13.0],
        z_left=[1e-3, 3e-3, -1e-3],
        z_right=[0.0, 1e-3, 1e-3],
        y_left=[2e-3, 0.0, 0.0],
        y_right=[-1e-3, -1e-3, 5e-3],
    )
    q = np.array([[9.0, 10.0, 10.5], [12.0, 13.0, 14.0]])
    v = irr.at(q)
    assert v.z_left.shape == (2, 3)
    np.testing.assert_allclose(v.z_left, [[0.0, 1e-3, 2e-3], [1e-3, -1e-3, 0.0]])
    np.testing.assert_allclose(v.y_right, [[0.0, -1e-3, -1e-3], [2e-3, 5e-3, 0.0]])
    s = irr.slope_at(q)
    np.testing.assert_allclose(s.z_left, [[0.0, 2e-3, 2e-3], [-2e-3, -2e-3, 0.0]])
    np.testing.assert_allclose(s.y_left, [[0.0, -2e-3, -2e-3], [0.0, 0.0, 0.0]])
    # Far outside, no error and a smooth (zero) track.
    far = irr.at([-1e6, 1e6])
    assert all(np.all(c == 0.0) for c in far)
    assert float(irr.at(10.5).z_right) == pytest.approx(0.5e-3)


def test_slope_matches_finite_differences_of_a_random_sample():
    irr = random_irregularity(200.0, 0.01, short_wave=False, seed=4)
    q = np.random.default_rng(0).uniform(1.0, 199.0, 50)
    h = 1e-4  # well inside one 0.01 m interval for almost all q; compare with the interval chord
    fd = (irr.at(q + h).z_left - irr.at(q - h).z_left) / (2 * h)
    same_interval = np.floor((q + h) / 0.01) == np.floor((q - h) / 0.01)
    np.testing.assert_allclose(irr.slope_at(q).z_left[same_interval], fd[same_interval], rtol=1e-6, atol=1e-12)


def test_zero_irregularity_and_immutability():
    none = TrackIrregularity.none()
    for c in (*none.at(np.linspace(-5, 5, 11)), *none.slope_at([0.5, 3.0])):
        np.testing.assert_array_equal(c, 0.0)
    z = np.array([0.0, 1e-3])
    irr = profile_irregularity([0.0, 1.0], z, z, z, z)
    z[1] = 5.0  # the container holds its own copy
    assert irr.z_left[1] == 1e-3
    with pytest.raises(ValueError):
        irr.z_left[0] = 1.0
