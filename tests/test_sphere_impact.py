"""The steel sphere on the [-45/0/45/90] IM7/8552 panel (the paper's §5.4,
examples/sphere_laminate_impact.json): issue 18's checks.

The panel's edges are clamped, so its momentum along the impact axis is not kept: the
clamps' reaction (a load cell on each) changes it, and the balance checked is the
sphere's and the panel's momentum against the clamps' impulse. CI runs the example
with its panel cut to 24 mm across for 60 us, until the sphere has turned back; the
slow lane runs the example itself and checks what the paper reports.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from conftest import EXAMPLES, deck_from
from impact_watch import watch_impact
from sphdmg.analysis.laminate_impact import (angle_between_directions, contact_pulse, face_damage_area,
                                             interface_delamination, passed_through, principal_direction)
from sphdmg.io.recorder import broken_pairs, mean_damage
from sphdmg.tools.bench.speed import SPHERE_CI_SIDE, panel_cut_to

pytestmark = pytest.mark.validation  # whole runs

SPEED = 138.0


def sphere_on_panel(side: float, end: str):
    d = panel_cut_to(EXAMPLES, "sphere_laminate_impact.json", side)
    d["time"]["end"] = end
    return deck_from(d)


def run_with_checks(deck):
    """The simulation at the end, the sphere's body gauge every step (its contact force
    and velocity along z) and each check's worst, taken every step (the energy balance
    every 10)."""
    watched = watch_impact(deck, SPEED, "sphere", every=1)
    return watched.sim, watched.history, watched.worst


def closest_to_back_face(sim, history) -> float:
    """How near the sphere's lowest particle came to the plane of the panel's back face
    over the run (negative: a sphere particle passed it), from watch_impact's history."""
    s = sim.scene
    panel = s.body[: s.n] == s.body_names.index("panel")
    return float(history["lowest"].min() - s.X[: s.n][panel, 2].min())


def test_the_coarse_sphere_impact_keeps_energy_and_momentum_and_turns_back():
    """The CI panel for 60 us. Measured: energy balance within 0.26 %, momentum balance
    to 3e-14, 0.05 % of the mass past 3x the impact speed; peak contact force 79.5 kN;
    the sphere leaves at 106.4 m/s, its lowest particle never nearer the plane of the
    back face than 4.1 mm."""
    sim, history, worst = run_with_checks(sphere_on_panel(SPHERE_CI_SIDE, "60 us"))
    assert history["force"].max() > 5e3, "the sphere must strike the panel"
    assert sim.first_failure is not None, "the panel must start to break"
    assert worst["energy"] < 0.03, worst
    assert worst["momentum"] < 0.005, worst
    assert worst["fast_mass"] < 1e-3, worst
    # its lowest particle starts half a spacing (0.39 mm) above the panel's top particles, at
    # 138 m/s 2.8 us away; the contact reaches across a spacing, so it is felt from 0 on
    pulse = contact_pulse(history["time"], history["force"])
    assert 0.0 < pulse["start"] < 2.83e-6, pulse
    assert history["velocity"][-1] > 0.0, "the sphere must turn back"
    assert closest_to_back_face(sim, history) > 0.0, "no sphere particle past the back face"


# ---------------------------------------------------------------- the shipped scene (slow lane)


def what_the_paper_reports(sim, deck, history) -> dict:
    """At the end of a run: whether a particle of the sphere ever passed the plane of
    the panel's back face (from `history`, watch_impact's), whether the back layer under
    the sphere has come off the panel (`passed_through`, which counts that as passing
    too), the damaged area of the front and back faces, the angle between each 0 and 90
    degree ply's fibres and the long axis of its matrix damage, and the area delaminated
    at each interface."""
    s, st = sim.scene, sim.state
    n = s.n
    panel = s.body[:n] == s.body_names.index("panel")
    sphere = ~panel
    spacing = float(deck.bodies["panel"].spacing)
    X, x = s.X[:n], st.x[:n]
    from sphdmg.analysis.fragments import fragments

    fragment, _ = fragments(s, st.damage, x, st.v)
    damaged = mean_damage(st, s) > 0.0
    angles = list(deck.bodies["panel"].geometry.stacking)
    codes = {name: k + 1 for k, name in enumerate(s.failure_modes)}
    matrix = damaged & np.isin(st.failure_mode[:n], [codes["matrix_tension"], codes["matrix_compression"]])
    off_fibre = {}
    for m, angle in enumerate(angles):
        chosen = matrix & (s.ply[:n] == m)
        if angle in (0.0, 90.0) and chosen.sum() >= 10:
            off_fibre[m] = angle_between_directions(principal_direction(X[chosen])[0], angle)
    return {
        "passed": closest_to_back_face(sim, history) < 0.0,
        "back_layer_off": passed_through(X, x, panel, sphere, fragment, spacing, 6e-3),
        "closest_to_back_face": closest_to_back_face(sim, history),
        "front": face_damage_area(X[panel], damaged[panel], spacing, X[panel, 2].max()),
        "back": face_damage_area(X[panel], damaged[panel], spacing, X[panel, 2].min()),
        "off_fibre": off_fibre,
        "delamination": interface_delamination(s.ply[:n], broken_pairs(st, s), spacing),
        "same_angle": [angles[m] == angles[m + 1] for m in range(len(angles) - 1)],
    }


@pytest.fixture(scope="module")
def shipped():
    deck = deck_from(EXAMPLE_DECK)
    sim, history, worst = run_with_checks(deck)
    return {"worst": worst, "history": history, **what_the_paper_reports(sim, deck, history)}


EXAMPLE_DECK = json.loads((EXAMPLES / "sphere_laminate_impact.json").read_text())


@pytest.mark.slow
def test_the_shipped_sphere_impact_keeps_energy_and_momentum_and_no_particle_runs_away(shipped):
    """Measured over the 100 us: energy balance within 0.11 %, momentum balance to 2e-13,
    2e-5 of the mass past 3x the impact speed."""
    worst = shipped["worst"]
    assert worst["energy"] < 0.03, worst
    assert worst["momentum"] < 0.005, worst
    assert worst["fast_mass"] < 1e-3, worst


@pytest.mark.slow
def test_the_sphere_turns_back_without_passing_the_back_face(shipped):
    """Measured: it leaves at 52.1 m/s. On the CI panel its lowest particle stays 4.1 mm
    above the plane of the back face, though the back layer under it comes off the
    panel in pieces (`back_layer_off`)."""
    assert shipped["history"]["velocity"].max() > 0.0, "the sphere's velocity must reverse"
    assert not shipped["passed"], shipped["closest_to_back_face"]


NOT_YET = "damage spreads over the whole panel: docs/decisions.md, Damage: The sphere on the laminate"


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason=NOT_YET + "; both faces are damaged nearly everywhere (3529 and 3509 mm^2)")
def test_the_back_face_is_damaged_over_a_larger_area_than_the_front(shipped):
    """Met with immediate growth (1767 against 475 mm^2), while the sphere went through."""
    assert shipped["back"] > shipped["front"], shipped


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason=NOT_YET)
def test_matrix_damage_lies_along_the_fibres_of_the_0_and_90_degree_plies(shipped):
    assert shipped["off_fibre"] and max(shipped["off_fibre"].values()) < 15.0, shipped["off_fibre"]


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason=NOT_YET)
def test_delamination_is_largest_between_plies_of_different_angle(shipped):
    area, same = shipped["delamination"], np.array(shipped["same_angle"])
    assert area[~same].min() > area[same].max(), area


@pytest.mark.slow
def test_the_contact_pulse_agrees_at_two_resolutions():
    """The CI panel (24 mm across) at one particle per 0.78 mm and per 0.39 mm ply
    ([-45/0/45/90]s and [-45/0/45/90]2s), 60 us: peak force and contact duration
    within 15 %. Measured: peaks 79.5 and 84.3 kN (6.1 % apart), durations 49.3 and
    46.8 us (5.0 %); the sphere leaves at 106.4 and 99.9 m/s. The fine run takes some
    26 minutes on one core."""
    pulses = []
    for k in (1, 2):
        d = panel_cut_to(EXAMPLES, "sphere_laminate_impact.json", SPHERE_CI_SIDE, repeat=k)
        d["time"]["end"] = "60 us"
        pulses.append(contact_pulse(*(lambda h: (h["time"], h["force"]))(run_with_checks(deck_from(d))[1])))
    coarse, fine = pulses
    assert coarse["ended"] and fine["ended"], pulses
    assert fine["peak"] == pytest.approx(coarse["peak"], rel=0.15), pulses
    assert fine["duration"] == pytest.approx(coarse["duration"], rel=0.15), pulses
