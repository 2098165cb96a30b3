"""The contact-patch filter of the irregularity (issue 10 item 5) against truth: the closed form
2 J1(ka)/(ka) against published Bessel values and the patch average by quadrature, its long- and short-wave
limits, the filtered profile against a direct average over the patch, the PSD law |H|² S, the Hertz
semi-axis against the circular closed form, the request option, and a simulation whose wheel-rail force
spectrum falls by |H|² where a linear track says it must."""

import numpy as np
import pytest
from pydantic import ValidationError
from scipy.integrate import quad
from scipy.signal import welch

from app.contract.simulation import ProfileIrregularityModel, RandomIrregularityModel, SimulationRequest
from solver.contact import ContactParameters
from solver.irregularity import (
    TrackIrregularity,
    contact_filter_gain,
    contact_filtered,
    random_irregularity,
    short_wave_spectrum,
)
from solver.simulation import simulate
from solver.track import FloatingSlabTrack, TrackModel
from solver.vehicle import Vehicle
from tests.tolerance import assert_close, assert_within

A = 0.006  # m, about the metro car's patch
TWO_PI = 2.0 * np.pi


def _patch_mean(ka: float) -> float:
    """Mean of cos(k x) over an ellipse of semi-axis a along x (chord 2b sqrt(1 − u²)), by quadrature."""
    value, _ = quad(lambda u: np.sqrt(1.0 - u * u) * np.cos(ka * u), -1.0, 1.0, limit=200)
    return value / (np.pi / 2.0)  # ∫ sqrt(1 − u²) du over [−1, 1] = π/2


# ------------------------------------------------------------------------------------ transfer function


def test_gain_equals_the_closed_form_at_published_bessel_values():
    # J1(1) = 0.4400505857, J1(2) = 0.5767248078, J1(5) = −0.3275791376 (Abramowitz & Stegun, Table 9.1).
    ka = np.array([1.0, 2.0, 5.0])
    expected = 2.0 * np.array([0.4400505857, 0.5767248078, -0.3275791376]) / ka
    assert_close("contact_filter_gain(ka / A, A)", contact_filter_gain(ka / A, A), expected, rtol=1e-9)
    # first zero of J1: 3.8317059702 (wavelength 1.64 a): the patch averages one whole wave out
    assert_within(
        "gain at the first zero of J1", abs(contact_filter_gain(3.8317059702 / A, A)), 5e-12
    )  # the root to 10 digits


@pytest.mark.parametrize("ka", [0.3, 1.5, 3.0, 6.0, 12.0])
def test_gain_is_the_mean_over_the_elliptical_patch(ka):
    assert_close("contact_filter_gain(ka / A, A)", contact_filter_gain(ka / A, A), _patch_mean(ka), atol=3e-12)


def test_gain_limits_long_and_short_waves():
    # Long waves: 1 − (ka)²/8, so the FRA band (λ ≥ 1 m, ka ≤ 0.04) is untouched to 2e-4.
    for ka in (1e-6, 1e-3, 0.04):
        assert_close("contact_filter_gain(ka / A, A)", contact_filter_gain(ka / A, A), 1.0 - ka**2 / 8.0, rtol=1e-7)
    assert contact_filter_gain(0.0, A) == 1.0
    assert contact_filter_gain(TWO_PI / 1.0, A) > 0.9995
    # Short waves: J1(z) ~ sqrt(2/(πz)) cos(z − 3π/4), so |H|² oscillates under 8/(π z³) with the mean
    # 4/(π z³): the power falls as (ka)^−3 (30 dB a decade).
    for z0 in (50.0, 200.0):
        z = np.linspace(z0, z0 + 20 * np.pi, 20001)
        mean = np.mean(contact_filter_gain(z / A, A) ** 2 * z**3)
        assert_close("mean", mean, 4.0 / np.pi, rtol=0.0003)
    z = np.linspace(20.0, 400.0, 4001)
    assert np.all(contact_filter_gain(z / A, A) ** 2 <= 8.0 / (np.pi * z**3) * 1.05)
    with pytest.raises(ValueError, match="semi_axis"):
        contact_filter_gain(1.0, 0.0)


# ------------------------------------------------------------------------------------ filtered profile


def test_filtered_profile_is_the_direct_average_over_the_patch():
    # waves of 5 mm - 5 cm only, so the filter changes the profile by a good part of itself
    irr = random_irregularity(3.0, 0.0005, class_=None, short_wave=True, seed=4, short_wave_range=(0.005, 0.05))
    out = contact_filtered(irr, A)
    np.testing.assert_array_equal(out.x, irr.x)
    np.testing.assert_array_equal(out.y_left, irr.y_left)
    for x0 in (0.7, 1.3, 2.2):
        # chord-weighted mean of the (linearly interpolated) profile over [x0 − a, x0 + a]
        u = np.linspace(-1.0, 1.0, 4001)
        w = np.sqrt(1.0 - u * u)
        direct = np.trapezoid(w * irr.at(x0 + A * u).z_left, u) / np.trapezoid(w, u)
        i = int(round(x0 / 0.0005))
        assert_close("out.z_left[i]", out.z_left[i], direct, atol=2e-3 * np.std(irr.z_left))
        assert abs(out.z_left[i] - irr.z_left[i]) > 0.1 * np.std(irr.z_left)  # it did change something


def test_a_sinusoid_is_scaled_by_the_gain_and_a_nonuniform_profile_is_resampled():
    lam = 0.02
    x = np.arange(0.0, 2.0 + 1e-12, 0.001)
    z = np.cos(TWO_PI * x / lam)
    out = contact_filtered(TrackIrregularity(x=x, z_left=z, z_right=-z, y_left=0 * x, y_right=0 * x), A)
    inner = (x > 0.1) & (x < 1.9)
    gain = float(contact_filter_gain(TWO_PI / lam, A))
    assert_close("out.z_left[inner]", out.z_left[inner], gain * z[inner], atol=1e-5 * abs(gain))
    assert_close("out.z_right[inner]", out.z_right[inner], -gain * z[inner], atol=1e-5 * abs(gain))
    # A non-uniform profile goes onto a uniform grid of its smallest spacing.
    xn = np.concatenate([np.arange(0.0, 1.0, 0.002), np.arange(1.0, 2.0 + 1e-12, 0.004)])
    zn = np.cos(TWO_PI * xn / 0.05)
    outn = contact_filtered(TrackIrregularity(x=xn, z_left=zn, z_right=zn, y_left=0 * xn, y_right=0 * xn), A)
    assert_close("np.diff(outn.x)", np.diff(outn.x), 0.002, rtol=1e-11)
    assert outn.x[0] == 0.0 and outn.x[-1] == pytest.approx(2.0)
    g = float(contact_filter_gain(TWO_PI / 0.05, A))
    fine, coarse = (outn.x > 0.2) & (outn.x < 0.9), (outn.x > 1.1) & (outn.x < 1.8)
    assert_close("outn.z_left[fine]", outn.z_left[fine], g * np.cos(TWO_PI * outn.x[fine] / 0.05), atol=1.5e-5)
    # 12.5 points a wavelength: the linear interpolant itself is 1.6 % low at the crests
    assert_close("outn.z_left[coarse]", outn.z_left[coarse], g * np.cos(TWO_PI * outn.x[coarse] / 0.05), atol=0.03)


def test_the_filter_pads_to_scipys_fast_length_of_a_real_fft():
    # The filter's FFTs are NumPy's; their padded length is the one scipy.fft.next_fast_len would choose.
    from scipy.fft import next_fast_len

    from solver.irregularity import _fast_real_fft_length

    rng = np.random.default_rng(7)
    sizes = [*range(1, 5001), *rng.integers(5001, 2**40, 500).tolist()]
    assert [_fast_real_fft_length(n) for n in sizes] == [next_fast_len(n, real=True) for n in sizes]


def test_filtered_psd_is_the_short_wave_psd_times_the_squared_gain():
    # One rail's short-wave sample (200 m, 80 000 points), Welch with 8192-point segments (0.049 1/m
    # resolution, ~40 averages): in each octave of 4-64 1/m the median of estimate / (|H|² S) is 1 within
    # the estimator's scatter (±20 %); the filter removes ~50 % of the power at 64 1/m.
    dx = 0.0025
    irr = random_irregularity(200.0, dx, class_=None, short_wave=True, seed=11)
    filt = contact_filtered(irr, A)
    f, pxx = welch(filt.z_left, fs=1.0 / dx, nperseg=8192)
    target = contact_filter_gain(TWO_PI * np.maximum(f, 1e-9), A) ** 2 * short_wave_spectrum(np.maximum(f, 1e-9))
    for j in range(4):
        sel = (f >= 4.0 * 2**j) & (f < 4.0 * 2 ** (j + 1))
        ratio = float(np.median(pxx[sel] / target[sel]))
        assert_within("|log(Welch / |H|² S)| per octave", abs(np.log(ratio)), 0.06)
    # and the unfiltered sample does not follow |H|² S where |H|² is small (the test can fail)
    f0, p0 = welch(irr.z_left, fs=1.0 / dx, nperseg=8192)
    sel = (f0 >= 50) & (f0 < 64)
    assert np.median(p0[sel] / target[sel]) > 1.6


def test_hertz_semi_axis_of_a_circular_contact_is_the_closed_form():
    # Equal curvature sums (wheel radius = rail crown radius R): the patch is a circle of radius
    # (3 P R / (4 E*))^(1/3) with E* = E / (2 (1 − ν²)) (Johnson, Contact Mechanics, §4.2).
    p, r, e, nu = 7e4, 0.35, 2.06e11, 0.3
    a, b = ContactParameters(wheel_radius=r, rail_crown_radius=r).semi_axes(p)
    expected = (3 * p * r / (4 * e / (2 * (1 - nu**2)))) ** (1 / 3)
    assert_close("circular Hertz patch radius", [a, b], expected, rtol=1e-12)
    # metro-b at its static wheel load (R0 = 0.42 m on a 0.3 m crown): a ≈ 6 mm along the track
    v = Vehicle()
    a, b = ContactParameters(wheel_radius=v.params.R0).semi_axes(v.static_wheel_load)
    assert 0.005 < a < 0.007 and b < a


# ----------------------------------------------------------------------------------------- the option


def test_contact_filter_option_validates_with_the_field_path():
    assert RandomIrregularityModel().contact_filter == "hertz"
    assert RandomIrregularityModel(contact_filter="none").contact_filter == "none"
    profile = {"type": "profile", "x": [0, 1], "z_left": [0, 0], "z_right": [0, 0]}
    assert ProfileIrregularityModel.model_validate(profile).contact_filter == "hertz"
    for bad in ("gauss", True, 1, None, "Hertz"):
        with pytest.raises(ValidationError) as err:
            SimulationRequest.model_validate(
                {"speed": 22.22, "irregularity": {"type": "random", "contact_filter": bad}}
            )
        assert ("irregularity", "random", "contact_filter") in [e["loc"] for e in err.value.errors()], bad
    with pytest.raises(ValidationError) as err:
        SimulationRequest.model_validate({"speed": 22.22, "irregularity": {**profile, "contact_filter": "x"}})
    assert ("irregularity", "profile", "contact_filter") in [e["loc"] for e in err.value.errors()]


# ------------------------------------------------------------------------------------------ simulation


@pytest.mark.slow
def test_filter_lowers_the_wheel_rail_force_spectrum_by_the_squared_gain():
    # 4 slabs, 0.4 s at 80 km/h, the same class-6 + short-wave sample with and without the filter.  For a
    # linear(ised) track the force spectrum at f = v/λ scales by |H(2π f / v)|²: the band ratios must match
    # the band-averaged |H|² (to 6 %) up to 1.5 kHz and stay 1 below 200 Hz (measured: 0.9965 / 0.6273 /
    # 0.3182 against 0.9965 / 0.6260 / 0.3148).
    vehicle, speed = Vehicle(), 22.22
    track = TrackModel(FloatingSlabTrack(n_slabs=4, slab_cutoff_hz=300))
    a = ContactParameters(wheel_radius=vehicle.params.R0).semi_axes(vehicle.static_wheel_load)[0]
    irr = random_irregularity(60.0, 0.0025, class_=6, seed=7)
    spectra = []
    for sample in (irr, contact_filtered(irr, a)):
        r = simulate(
            vehicle, track, speed, sample, time_step=5e-5, duration=0.4, output_interval=1e-4, fade_in_length=1
        )
        keep = r.time > 0.1
        p = r.signals["wheel_rail_vertical_force"].data[keep]
        spectra.append(np.abs(np.fft.rfft(p - p.mean(axis=0), axis=0)) ** 2)
        f = np.fft.rfftfreq(int(keep.sum()), r.time[1] - r.time[0])
    h2 = contact_filter_gain(TWO_PI * f / speed, a)[:, None] ** 2
    for lo, hi, tol in ((20, 200, 2e-5), (500, 1000, 0.01), (1000, 1500, 0.06)):
        band = (f >= lo) & (f < hi)
        ratio = spectra[1][band].sum() / spectra[0][band].sum()
        expected = (h2[band] * spectra[0][band]).sum() / spectra[0][band].sum()
        assert_close(f"filtered / unfiltered band power, {lo}-{hi} Hz", ratio, expected, rtol=tol)
    band = (f >= 1000) & (f < 1500)
    assert spectra[1][band].sum() < 0.5 * spectra[0][band].sum()


@pytest.mark.slow
def test_default_comes_from_defaults_json_and_the_request_applies_the_static_load_patch():
    from app.contract.registry import run_with_series
    from solver.track import defaults

    assert RandomIrregularityModel().contact_filter == defaults()["irregularity"]["contact_filter"]["value"]
    short = {"speed": 22.22, "track": {"n_slabs": 3, "slab_cutoff_hz": 300}, "duration": 0.05}
    info = {}
    for name in ("hertz", "none"):
        body = {**short, "irregularity": {"type": "random", "seed": 1, "contact_filter": name}}
        info[name] = run_with_series("simulation", SimulationRequest.model_validate(body))[0]["irregularity"]
    v = Vehicle()
    a = ContactParameters(wheel_radius=v.params.R0).semi_axes(v.static_wheel_load)[0]
    assert info["hertz"]["contact_filter"] == "hertz" and info["hertz"]["contact_semi_axis_m"] == pytest.approx(a)
    assert info["none"]["contact_filter"] == "none" and "contact_semi_axis_m" not in info["none"]
    # the same sample, its centimetre waves averaged out: a little less variance
    assert info["hertz"]["rms_z_left_m"] < info["none"]["rms_z_left_m"]


@pytest.mark.slow
def test_validation_section_generator_quick_version(tmp_path):
    from docs.validation_contact import section_contact_filter

    base = {"track": {"n_slabs": 3, "slab_cutoff_hz": 300}, "duration": 0.25}
    md = section_contact_filter(tmp_path, number=99, base=base, seeds=(1,), steps=(1e-4, 5e-5))
    assert md.startswith("## 99. Contact filter and time step")
    assert (tmp_path / "contact_filter_third_octave.png").stat().st_size > 10_000
    assert 'Default: `contact_filter = "hertz"`' in md and "Default: `time_step = 5e-5` s" in md
    # the filter table: H at 1000 Hz for 80 km/h is the closed form at the metro car's patch
    v = Vehicle()
    a = ContactParameters(wheel_radius=v.params.R0).semi_axes(v.static_wheel_load)[0]
    k = TWO_PI * 1000 / 22.22
    assert f"| 1000 | 2.22 | {k * a:.3f} | {contact_filter_gain(k, a):.4f} |" in md
    # one convergence row per filter and peak, and no undefined numbers in the tables
    for name in ("none", "hertz"):
        assert md.count(f"| {name} | 1 | ") == 4
    assert "nan" not in md.split("**Against")[0]


@pytest.mark.slow
def test_a_measured_profile_of_centimetre_waves_is_averaged_out_by_the_patch():
    from app.contract.registry import run_with_series

    # 1 cm waves (ka = 3.8, the first zero of H for metro-b) on both rails, sampled every mm over 20 m
    x = np.arange(20.0, 40.0, 0.001)
    z = (1e-5 * np.sin(TWO_PI * x / 0.01)).tolist()
    short = {"speed": 22.22, "track": {"n_slabs": 3, "slab_cutoff_hz": 300}, "duration": 0.05}
    profile = {"type": "profile", "x": x.tolist(), "z_left": z, "z_right": z}  # default: "hertz"
    info = run_with_series("simulation", SimulationRequest.model_validate({**short, "irregularity": profile}))[0]
    assert info["irregularity"]["contact_filter"] == "hertz" and info["irregularity"]["samples"] == x.size
    assert info["irregularity"]["rms_z_left_m"] < 0.01 * np.std(z)  # unfiltered: 1e-5/√2 m
