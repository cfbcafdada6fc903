"""Oscillating plate (examples/oscillating_plate_2d.json; Gray, Monaghan & Swift 2001):
a plane-strain cantilever released in its first bending mode. The period of the
tip velocity must match the Euler-Bernoulli plane-strain first mode,
``sphdmg.analysis.plate.first_mode_frequency``.

Reference and what to expect. At L/H = 10 the beam is not slender: the
Timoshenko first mode (shear, kappa = 5/6, and rotary inertia; plane-strain
E / (1 - nu^2)) lies 0.95 % below Euler-Bernoulli, so a converged plane-strain
solid oscillates with a period about 1 % (plus a little clamp-root compliance)
longer than the reference. Measured (period error against Euler-Bernoulli, from
the zero crossings of the tip velocity):

    H / spacing          6         10        20
    hourglass 10      +2.60 %   +1.82 %   +1.10 %
    hourglass 1       +13.7 %   +5.96 %   +2.29 %
    hourglass 0       +15.9 %   +6.71 %   +2.52 %

At a few particles through the thickness the SPH bending stiffness is too low
(without hourglass control the error falls about as spacing^2, towards roughly
+1.1 %, the Timoshenko value plus root compliance); the Ganzenmueller springs
restore much of it. The amplitude does not matter at v_f = 0.01: v_f = 0.001,
0.003, 0.01 give the same period to 0.01 %.

The default test runs the example at H / spacing = 6 (378 particles, one full
period of the tip velocity, a few seconds) and asserts 3.5 %: the +2.6 % it
achieves, with 0.9 points of margin so that small, legitimate changes of the
scheme (kernel, hourglass form, time step) do not trip it while a broken bending
response (no hourglass control gives +16 %) or a broken clamp does. The slow
test runs the example as it is (H / spacing = 10) and asserts the 3 % target;
run it with ``-m slow`` (about 40 s more).

Timing: about 9 s for the coarse run on 2 idle cores. With numba's OpenMP layer
and its default spin-waiting, another busy process on the same cores made the
same run take 120 s; ``OMP_WAIT_POLICY=PASSIVE`` brings it back to 9 s.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from sphdmg.analysis.plate import first_mode_frequency
from sphdmg.analysis.signals import fit_sine, period_from_crossings, zero_crossings
from sphdmg.deck.load import load_deck
from sphdmg.solver import run

pytestmark = pytest.mark.validation  # the lanes: tests/conftest.py

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "oscillating_plate_2d.json"
H = 0.02
COARSE = [f"bodies.plate.spacing={H / 6!r}"]
BAND = 0.2  # hysteresis of the crossing detector, a fraction of the amplitude (the gauge rings a little)
COARSE_TOLERANCE = 0.035
TARGET = 0.03


def _reference_period(deck) -> float:
    m = deck.materials["plate"]
    v = deck.bodies["plate"].velocity
    g = deck.bodies["plate"].geometry
    thickness = g.max[1] - g.min[1]
    omega = first_mode_frequency(v.length, thickness, m.youngs_modulus, m.poisson_ratio, m.density)
    return 2.0 * np.pi / omega


def _run(overrides=()):
    deck = load_deck(EXAMPLE, overrides=list(overrides), output="unused.h5")
    r = run(deck, write=False, progress=False)
    g = r.gauges["tip"]
    T_ref = _reference_period(deck)
    t, v = g["time"], g["velocity_y"]
    T = period_from_crossings(t, v, band=BAND)
    omega, amplitude, _, _ = fit_sine(t, v, 2.0 * np.pi / T)
    return {"deck": deck, "result": r, "T_ref": T_ref, "T": T, "T_fit": 2.0 * np.pi / omega,
            "amplitude": amplitude, "error": T / T_ref - 1.0}


def _report(name, m):
    s = m["result"].summary
    print(f"{name}: {s['particles']} particles, {s['steps']} steps, {s['wall_time']:.1f} s wall; "
          f"period {m['T']:.5f} s (fit {m['T_fit']:.5f} s) against {m['T_ref']:.5f} s: {100 * m['error']:+.2f} %")


@pytest.fixture(scope="module")
def coarse():
    m = _run(COARSE)
    _report("H/6", m)
    return m


# ---------------------------------------------------------------- the period estimators


def _noisy_sine(T=0.25, offset=0.3, n=4001, periods=2.3, ripple=0.05):
    t = np.linspace(0.0, periods * T, n)
    y = offset + np.sin(2 * np.pi * t / T + 0.4) + ripple * np.sin(2 * np.pi * 37.3 * t / T)
    return t, y


def test_zero_crossings_of_a_clean_sine_are_exact():
    T = 0.25
    t = np.linspace(0.0, 2.2 * T, 2001)
    tc = zero_crossings(t, np.cos(2 * np.pi * t / T))
    np.testing.assert_allclose(tc, T * np.array([0.25, 0.75, 1.25, 1.75]), atol=2e-5 * T)
    np.testing.assert_allclose(zero_crossings(t, np.cos(2 * np.pi * t / T), direction=1), [0.75 * T, 1.75 * T], atol=2e-5 * T)
    np.testing.assert_allclose(zero_crossings(t, np.cos(2 * np.pi * t / T), direction=-1), [0.25 * T, 1.25 * T], atol=2e-5 * T)
    assert period_from_crossings(t, np.cos(2 * np.pi * t / T)) == pytest.approx(T, rel=1e-6)
    # a sample exactly at zero is one crossing, not two
    assert len(zero_crossings(np.arange(5.0), np.array([-2.0, -1.0, 0.0, 1.0, 2.0]))) == 1
    assert len(zero_crossings(np.arange(3.0), np.array([1.0, 0.0, 1.0]))) == 0


def test_period_of_a_noisy_offset_sine():
    T = 0.25
    t, y = _noisy_sine(T)
    # without hysteresis the ripple crosses zero several times at each crossing
    assert len(zero_crossings(t, y)) > len(zero_crossings(t, y, band=BAND))
    # an offset shifts up and down crossings oppositely: next-but-one crossings cancel it
    assert period_from_crossings(t, y, band=BAND) == pytest.approx(T, rel=2e-3)
    assert period_from_crossings(t, y, direction=1, band=BAND) == pytest.approx(T, rel=2e-3)
    omega, amplitude, _, offset = fit_sine(t, y, 2 * np.pi / T * 1.05)
    assert omega == pytest.approx(2 * np.pi / T, rel=1e-3)
    assert amplitude == pytest.approx(1.0, rel=1e-2)
    assert offset == pytest.approx(0.3, abs=1e-2)


def test_a_half_period_is_not_enough():
    T = 0.25
    t = np.linspace(0.0, 1.2 * T, 1001)  # two crossings of cos: half a period
    with pytest.raises(ValueError, match="full period"):
        period_from_crossings(t, np.cos(2 * np.pi * t / T))
    with pytest.raises(ValueError):
        zero_crossings(t, np.cos(t), band=1.0)


# ---------------------------------------------------------------- the plate


def test_example_is_the_standard_plate():
    deck = load_deck(EXAMPLE, output="unused.h5")
    m = deck.materials["plate"]
    assert (m.density, m.youngs_modulus, m.poisson_ratio) == (1000.0, 2e6, 0.3975)
    v = deck.bodies["plate"].velocity
    assert (v.clamp, v.length) == (0.0, 0.2)
    c = np.sqrt(m.youngs_modulus / (3 * (1 - 2 * m.poisson_ratio)) / m.density)
    assert v.tip_velocity / c == pytest.approx(0.01, rel=1e-6)
    # at least one full period of the tip velocity (its third zero crossing at 1.25 T) fits in the run
    assert deck.time.end > 1.35 * _reference_period(deck)


def test_coarse_plate_period(coarse):
    """H / spacing = 6: the period within 3.5 % of Euler-Bernoulli (measured +2.6 %)."""
    assert abs(coarse["error"]) <= COARSE_TOLERANCE, f"period error {100 * coarse['error']:+.2f} %"
    # the crossings and a sine fit over the whole history agree: the signal is the first mode
    assert coarse["T_fit"] == pytest.approx(coarse["T"], rel=3e-3)


def test_coarse_plate_keeps_its_amplitude_and_energy(coarse):
    r = coarse["result"]
    v0 = coarse["deck"].bodies["plate"].velocity.tip_velocity
    # elastic and inviscid: the tip velocity amplitude stays (the gauge particle sits at x = L - dx/2)
    assert coarse["amplitude"] == pytest.approx(v0, rel=0.05)
    total = r.energy["total"]  # kinetic + strain + hourglass springs; the clamp does no work
    assert np.max(np.abs(total / total[0] - 1)) < 2e-4  # measured 1.3e-5


def test_fixed_clamp_does_no_work(coarse):
    """A clamp never moves, so it does no work and the summary's energy balance closes."""
    s = coarse["result"].summary
    assert abs(s["boundary_work"]) < 1e-3 * s["energy_initial"]
    assert abs(s["energy_drift"]) < 5e-3


@pytest.mark.slow
def test_plate_period_within_3_percent(coarse):
    """The example as it is (H / spacing = 10, 1050 particles): the 3 % target, and
    closer to Euler-Bernoulli than the coarse run (the error falls with the spacing)."""
    full = _run()
    _report("H/10", full)
    assert abs(full["error"]) <= TARGET, f"period error {100 * full['error']:+.2f} %"
    assert full["T_fit"] == pytest.approx(full["T"], rel=3e-3)
    assert abs(full["error"]) < abs(coarse["error"])
