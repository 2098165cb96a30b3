"""solver/contact.py against formulas evaluated by hand here: the Hertz constant and force (SPEC §4), Kalker's
creep coefficients at a circular contact (Hertz's contact radius, Kalker's table), and the Shen-Hedrick-Elkins
saturation at its limits.

Kalker's coefficients at g = a/b = 1 are those of J.J. Kalker, *On the rolling contact of two elastic bodies in
the presence of dry friction* (thesis, Delft 1967), tabulated in Kalker, *Three-dimensional elastic bodies in
rolling contact* (Kluwer 1990), Table E3, and in K.L. Johnson, *Contact Mechanics* (CUP 1985), §8.4.  They are
typed here from those tables for ν = 0.25 and ν = 0.5, independently of ``solver/data/defaults.json``.
"""

import math

import numpy as np
import pytest

from solver.contact import ContactParameters, creep_coefficients, hertz_force, hertz_stiffness, saturate

# Kalker (1967), circular contact g = 1: (C11, C22, C23) for ν = 0.25 and ν = 0.5.
KALKER_G1 = {0.25: (4.12, 3.67, 1.47), 0.5: (5.20, 3.98, 1.63)}


def test_hertz_constant_and_force_by_hand():
    # SPEC §4: G = 4.57 R^-0.149 1e-8 (conical) and 3.86 R^-0.115 1e-8 (worn), P = (dZ/G)^1.5.
    g_conical = 4.57 * math.exp(-0.149 * math.log(0.42)) * 1e-8
    g_worn = 3.86 * math.exp(-0.115 * math.log(0.42)) * 1e-8
    assert ContactParameters(wheel_radius=0.42).hertz_constant == pytest.approx(g_conical, rel=1e-12)
    assert ContactParameters(wheel_radius=0.42, tread="worn").hertz_constant == pytest.approx(g_worn, rel=1e-12)
    assert g_conical == pytest.approx(5.2006e-8, rel=1e-4)  # the value quoted in defaults.json
    # 70 kN (the metro car's static wheel load) needs dZ = G P^(2/3) = 8.83e-5 m (1698.5 × 5.2006e-8)
    dz = g_conical * 70e3 ** (2 / 3)
    assert dz == pytest.approx(8.833e-5, rel=1e-3)
    assert hertz_force(np.array([dz]), g_conical)[0] == pytest.approx(70e3, rel=1e-12)
    # a quarter of the approach: an eighth of the force
    assert hertz_force(np.array([dz / 4]), g_conical)[0] == pytest.approx(70e3 / 8, rel=1e-12)
    # loss of contact
    np.testing.assert_array_equal(hertz_force(np.array([-1e-6, 0.0]), g_conical), [0.0, 0.0])
    # tangent stiffness against a central difference of the force law
    h = 1e-10
    fd = (((dz + h) / g_conical) ** 1.5 - ((dz - h) / g_conical) ** 1.5) / (2 * h)
    assert hertz_stiffness(np.array([70e3]), g_conical)[0] == pytest.approx(fd, rel=1e-6)


def test_kalker_coefficients_at_a_circular_contact_equal_kalkers_table():
    """Rail crown radius = wheel radius: a circular Hertz contact of radius a = (3 N R / (4 E*))^(1/3)
    (Johnson 1985, eq. 4.22, with E* = E / (2 (1 − ν²)) for equal materials), and Kalker's g = 1 row."""
    R, E, nu = 0.42, 2.06e11, 0.3
    params = ContactParameters(wheel_radius=R, rail_crown_radius=R, youngs_modulus=E, poisson_ratio=nu)
    N = 70e3
    e_star = E / (2 * (1 - nu**2))
    a = (3 * N * R / (4 * e_star)) ** (1 / 3)
    assert 5e-3 < a < 7e-3  # a 6 mm contact patch
    G = E / (2 * (1 + nu))
    # ν = 0.3 by linear interpolation in ν between Kalker's ν = 0.25 and ν = 0.5 columns
    c11, c22, c23 = (lo + (nu - 0.25) / 0.25 * (hi - lo) for lo, hi in zip(*KALKER_G1.values(), strict=True))
    f11, f22, f23, f33 = (float(f) for f in creep_coefficients(np.array(N), params))
    assert f11 == pytest.approx(G * a * a * c11, rel=1e-3)
    assert f22 == pytest.approx(G * a * a * c22, rel=1e-3)
    assert f23 == pytest.approx(G * (a * a) ** 1.5 * c23, rel=1e-3)
    # magnitudes an engineer knows: f11 ~ 10 MN at a 70 kN wheel load
    assert 8e6 < f11 < 1.4e7


def test_kalker_coefficients_scale_with_the_normal_load():
    """The contact semi-axes grow as N^(1/3): f11, f22 ∝ N^(2/3), f23 ∝ N, f33 ∝ N^(4/3); zero without load."""
    params = ContactParameters()
    lo = np.array(creep_coefficients(np.array(10e3), params), dtype=float)
    hi = np.array(creep_coefficients(np.array(80e3), params), dtype=float)
    np.testing.assert_allclose(hi / lo, [4.0, 4.0, 8.0, 16.0], rtol=1e-12)  # 8^(2/3), 8^(2/3), 8, 8^(4/3)
    np.testing.assert_array_equal(np.array(creep_coefficients(np.array([-5.0, 0.0]), params)), 0.0)
    # the default contact (wheel 0.42 m, crown 0.30 m) is an ellipse longer along the rail: f11 > f22
    f11, f22, f23, f33 = (float(f) for f in creep_coefficients(np.array(70e3), params))
    assert f11 > f22 > 0 and f23 > 0 and f33 > 0


def test_saturation_at_its_limits():
    mu, N = 0.3, 50e3
    muN = mu * N
    # small creep force: unchanged to first order, F' = F (1 − β/3 + β²/27)
    F = 1e-4 * muN
    fx, fy, mz = saturate(np.array(F * 0.6), np.array(F * 0.8), np.array(7.0), np.array(N), mu)
    assert math.hypot(float(fx), float(fy)) == pytest.approx(F * (1 - 1e-4 / 3), rel=1e-9)
    # β = 1 by hand: μN (1 − 1/3 + 1/27); the direction and the spin moment scale alike
    fx, fy, mz = saturate(np.array(0.6 * muN), np.array(-0.8 * muN), np.array(100.0), np.array(N), mu)
    ratio = 1 - 1 / 3 + 1 / 27
    np.testing.assert_allclose([float(fx), float(fy), float(mz)], [0.6 * muN * ratio, -0.8 * muN * ratio, 100 * ratio])
    # β = 3: exactly μN; beyond: μN, never more
    for beta in (3.0, 3.5, 100.0):
        fx, fy, _ = saturate(np.array(beta * muN), np.array(0.0), np.array(0.0), np.array(N), mu)
        assert float(fx) == pytest.approx(muN, rel=1e-12)
    # monotonic: a larger creep force never gives a smaller saturated force
    betas = np.linspace(0, 5, 501)
    sat = saturate(betas * muN, np.zeros_like(betas), np.zeros_like(betas), np.full_like(betas, N), mu)[0]
    assert np.all(np.diff(sat) >= -1e-9 * muN)
    # no normal load: no tangential force
    out = saturate(np.array([1e3]), np.array([1e3]), np.array([1.0]), np.array([0.0]), mu)
    np.testing.assert_array_equal(np.concatenate(out), 0.0)
