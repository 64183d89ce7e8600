"""Field diagnostics (§3.1 classification) on constructed fields with known answers."""
import numpy as np
import pytest

from cavities import physics
from cavities.analysis import diagnostics as dg
from cavities.parameters import preset

P, _ = preset("fig3_1")
X = (np.arange(400) + 0.5) / 400


def _box(c, w):
    return (np.abs(((X - c + 0.5) % 1) - 0.5) < w / 2).astype(float)


def test_cavities_sizes_across_the_periodic_seam_and_packing():
    phi_g = 0.05 + 0.93 * _box(0.98, 0.1) + 0.93 * _box(0.4, 0.05)
    phi = np.where(phi_g > 0.9, 0.999, 0.35)
    r = dg.diagnose(X, dict(phi_g=phi_g, phi=phi, d=(phi_g > 0.5) * 1.0), P)
    assert r.state == "cavities"
    assert sorted(r.sizes) == pytest.approx([0.05, 0.1], abs=1.5 / 400)
    assert r.packing_phi_s == pytest.approx(0.65) and r.packing_phi_s_spread == pytest.approx(0, abs=1e-12)
    assert r.gas == pytest.approx(np.mean(phi_g))


def test_pore_bubble_keeps_its_solid_and_uniform_is_uniform():
    phi_g = 0.2 + 0.25 * _box(0.5, 0.2)
    r = dg.diagnose(X, dict(phi_g=phi_g, phi=np.full_like(X, 0.5), d=0 * X), P)
    assert r.state == "pore-bubbles" and r.sizes == pytest.approx([0.2], abs=1.5 / 400)
    r = dg.diagnose(X, dict(phi_g=0.275 + 1e-3 * np.sin(2 * np.pi * X), phi=0 * X + 0.48, d=0 * X), P)
    assert r.state == "uniform" and r.regions == []


def test_energies_of_a_uniform_state_and_of_a_gradient():
    phi_g, phi = np.full_like(X, 0.275), np.full_like(X, 0.48)
    e = dg.diagnose(X, dict(phi_g=phi_g, phi=phi, d=0 * X), P).energies
    J = physics.jacobian(0.48, P.phi0)
    assert e["mixing"] == pytest.approx(float(physics.mixing_energy(0.275, 0.48, P)))
    assert e["elastic"] == pytest.approx(float(physics.skeleton(P).energy_1d(J) / J))
    assert e["interface"] == 0 and e["damage"] == 0
    # a sinusoid of amplitude A in phi_g at fixed phi: interface energy (Gamma1+Gamma2-Gamma3) A^2 k^2 / 4
    A, k = 0.01, 2 * np.pi * 3
    e = dg.diagnose(X, dict(phi_g=0.275 + A * np.sin(k * X), phi=phi, d=0 * X), P).energies
    assert e["interface"] == pytest.approx(P.Gamma * A**2 * k**2 / 4, rel=1e-3)
