"""Hammer impact test: the time-domain route (Zhai + FRF estimate) against the modal analysis of the slab
on its springs and against the exact frequency-domain accelerance."""

import numpy as np
import pytest

from solver import Slab, SpringSupport, modal_analysis
from solver.impact import HalfSine, SampledForce, bare_slab_accelerance, hammer_test
from solver.track import FastenerParameters, FloatingSlabTrack, SpringParameters, TrackModel


def _peaks_near(freq, mag, targets, rel=0.05):
    out = []
    for f0 in targets:
        band = (freq > f0 * (1 - rel)) & (freq < f0 * (1 + rel))
        out.append(freq[band][np.argmax(mag[band])])
    return np.array(out)


def test_bare_slab_frf_peaks_at_the_spring_supported_frequencies():
    """Light damping: the accelerance peaks sit on the natural frequencies of the modal analysis."""
    slab = Slab(damping_ratio=0.002)
    springs = SpringParameters(vertical_damping=500.0)
    tm = TrackModel(FloatingSlabTrack(slab=slab, springs=springs, n_slabs=1))
    corner = (0.4, 0.4)  # off every nodal line of the low modes
    r = hammer_test(tm, corner, pulse=HalfSine(5e3, 1e-3), duration=20.0, time_step=2e-4, output_interval=2e-4)
    frf = r.frf["p1(0.400,0.400)"]
    f, mag = frf["frequency_hz"], frf["magnitude"]
    modes = modal_analysis(slab, "mindlin", springs=SpringSupport(6.9e6, 500.0, springs.on(slab)))
    expected = np.concatenate([modes.rigid_frequencies_hz, modes.elastic_frequencies_hz[:4]])
    # the three rigid-body modes on the springs are only 7 % apart: look in a narrow window each
    found = _peaks_near(f, mag, expected, rel=0.02)
    np.testing.assert_allclose(found, expected, rtol=1e-2)


def test_time_domain_frf_equals_the_exact_accelerance():
    tm = TrackModel(FloatingSlabTrack(n_slabs=1))  # default damping: ζ = 0.05 and 75 kN·s/m springs
    pts = np.array([[4.53, 0.825], [2.0, 2.325]])
    r = hammer_test(tm, (4.53, 0.825), pts, pulse=HalfSine(5e3, 2e-3), duration=4.0)
    f = r.frf["p1(4.530,0.825)"]["frequency_hz"]
    band = (f > 5) & (f < 150)
    exact = bare_slab_accelerance(tm, np.array([[4.53, 0.825]]), pts, f[band])
    for j, label in enumerate(r.frf):
        ours = r.frf[label]["magnitude"][band]
        np.testing.assert_allclose(ours, np.abs(exact[:, j]), rtol=0.03, atol=0.01 * np.abs(exact[:, j]).max())


def test_mounted_track_with_unloaded_fasteners_reduces_to_the_bare_slab():
    """Two code paths: the full track's force function (rails on zero-stiffness pads) against the bare
    slab's matrices — the slab response must be the same."""
    pads_off = FastenerParameters(
        vertical_stiffness=0.0, vertical_damping=0.0, lateral_stiffness=0.0, lateral_damping=0.0
    )
    tm = TrackModel(FloatingSlabTrack(n_slabs=2, slab_cutoff_hz=300.0, fasteners=pads_off))
    kw = dict(
        point=(3.0, 1.0),
        response_points=np.array([[3.0, 1.0], [7.0, 2.5]]),
        pulse=HalfSine(5e3, 2e-3),
        slab=2,
        duration=0.3,
    )
    mounted = hammer_test(tm, mounted=True, **kw)
    bare = hammer_test(tm, mounted=False, **kw)
    a, b = mounted.signals["slab_acceleration"].data, bare.signals["slab_acceleration"].data
    np.testing.assert_allclose(a, b, rtol=0, atol=1e-9 * np.abs(b).max())
    assert mounted.model["degrees_of_freedom"] > 10 * bare.model["degrees_of_freedom"]


def test_mounted_rails_carry_part_of_the_impact():
    tm = TrackModel(FloatingSlabTrack(n_slabs=3, slab_cutoff_hz=300.0))
    kw = dict(point=(4.53, 0.825), pulse=HalfSine(5e3, 2e-3), slab=2, duration=0.3)
    mounted, bare = hammer_test(tm, mounted=True, **kw), hammer_test(tm, mounted=False, **kw)
    # the rails (mass, and their bending stiffness to the neighbouring slabs) reduce the slab's response
    peak_m = np.abs(mounted.signals["slab_displacement"].data).max()
    peak_b = np.abs(bare.signals["slab_displacement"].data).max()
    assert 0.3 * peak_b < peak_m < peak_b
    assert mounted.signals["hammer_force"].data.max() == pytest.approx(5e3, rel=1e-3)


def test_pulses_and_bad_input():
    assert HalfSine(1e3, 1e-3)(0.5e-3) == pytest.approx(1e3)
    assert HalfSine(1e3, 1e-3)(2e-3) == 0.0
    s = SampledForce([0.0, 1e-3, 2e-3], [0.0, 10.0, 0.0])
    assert s(0.5e-3) == pytest.approx(5.0) and s(5e-3) == 0.0
    with pytest.raises(ValueError, match="increase"):
        SampledForce([0.0, 0.0, 1.0], [1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match="outside the slab"):
        hammer_test(FloatingSlabTrack(n_slabs=1), (10.0, 1.0), duration=0.01)
