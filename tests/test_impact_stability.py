"""The impact scenes of issue 18 stay stable and conservative while a body comes apart.

- A steel ball of 3 mm radius at 100 m/s onto a free 10 x 10 x 2 mm cross-ply IM7/8552
  quarter plate, Chang-Chang with tension and compression modes and immediate growth
  (examples/ball_cross_ply_impact.json).
  It used to run away as the plate broke: its energy grew tenfold and most of the plate
  flew off at over 300 m/s. The cause was a failed bond's contact that started pressed
  (docs/decisions.md, Damage: *The ball on the cross-ply plate*).
- The paper's steel cube at 240 m/s onto a brittle plate (examples/cube_plate_impact.json).

Both run to their end with momentum and energy conserved and no particle faster than
three times the impact speed (issue 18's bounds: energy within 3 %, momentum within
0.5 %, less than 0.1 % of the mass faster)."""

import pytest

from conftest import EXAMPLES, deck_from
from impact_watch import watch_impact
from sphdmg.tools.bench.speed import impact_deck

pytestmark = pytest.mark.validation  # the lanes: tests/conftest.py

IMPACT_SPEED = 100.0


def ball_on_cross_ply(layers: int) -> dict:
    """examples/ball_cross_ply_impact.json with `layers` particles through the plate, one
    a ply, the ball half a spacing above it (as `sphdmg bench --only impacts` runs it)."""
    return deck_from(impact_deck(EXAMPLES, "ball_cross_ply_impact.json", layers))


def cube_on_brittle_plate(layers: int) -> dict:
    """examples/cube_plate_impact.json with `layers` particles through the plate."""
    return deck_from(impact_deck(EXAMPLES, "cube_plate_impact.json", layers))


def impact(deck, impact_speed: float = IMPACT_SPEED, projectile: str = "ball") -> dict:
    """Every 10 steps: the energy balance, the momentum along the impact axis, and the
    mass moving faster than three times the impact speed, each at its worst; the
    projectile's mean velocity along the axis at the end."""
    watched = watch_impact(deck, impact_speed, projectile)
    sim = watched.sim
    s, st, n = sim.scene, sim.state, sim.scene.n
    hitting = s.body[:n] == s.body_names.index(projectile)
    ledger = sim.measure_energy()
    projectile_velocity = float(s.mass[:n][hitting] @ st.v[:n][hitting, 2] / s.mass[:n][hitting].sum())
    return {**watched.worst, "time": sim.time, "fracture": ledger.fracture / watched.initial_energy,
            "broken": int((st.damage >= 1).sum()), "projectile_velocity": projectile_velocity}


@pytest.mark.parametrize("layers", [
    pytest.param(4, id="coarse"),  # 0.5 mm, [0/90]s
    pytest.param(8, id="issue", marks=pytest.mark.slow)])  # 0.25 mm, [0/90]2s: the example
def test_the_ball_on_a_cross_ply_plate_does_not_run_away(layers):
    """Measured (worst over the run): energy balance 0.036 % (coarse) and 0.06 % (the issue's
    0.25 mm scene; 0.85 and 1.07 % while a cascade's fracture was booked only in part),
    peak speed 239 m/s in the latter. Momentum along the impact axis is kept to
    round-off (1e-15) now that the mirror images of a pair across a symmetry plane share
    their damage; before, it drifted by 0.50 % and 0.61 %. Before the contact fix the
    issue's scene stopped at 3.9 us on the energy guard, a plate particle at 1011 m/s."""
    _assert_stable(impact(ball_on_cross_ply(layers)), 12e-6)


def _assert_stable(found: dict, end: float):
    assert found["time"] == pytest.approx(end, rel=1e-9)
    assert found["broken"] > 0 and found["fracture"] > 0, "the target must break for the test to mean anything"
    assert found["energy"] < 0.03, found
    assert found["momentum"] < 1e-12, found
    assert found["fast_mass"] < 1e-3, found


@pytest.fixture(scope="module")
def cube_coarse() -> dict:
    return impact(cube_on_brittle_plate(3), 240.0, "cube")


def test_the_cube_goes_through_the_brittle_plate_without_blowing_up(cube_coarse):
    """Three particles through the plate. Measured: energy balance 0.15 % (0.96 % while a
    cascade's fracture was booked only in part), momentum 1e-15, peak speed 514 m/s
    (under 720); the cube leaves at 210 m/s."""
    _assert_stable(cube_coarse, 30e-6)
    assert -240.0 < cube_coarse["projectile_velocity"] < -150.0, cube_coarse


@pytest.mark.slow
def test_the_shipped_cube_scene_and_its_residual_velocity(cube_coarse):
    """The example's six particles through the plate: as stable, and the cube's residual
    velocity within 15 % of the coarse run's. Measured: energy 0.06 % (0.66 % before the
    cascade's fracture was booked whole), momentum 6e-15, peak speed 542 m/s; 204.4
    against 210.2 m/s (2.8 %)."""
    shipped = impact(cube_on_brittle_plate(6), 240.0, "cube")
    _assert_stable(shipped, 30e-6)
    assert shipped["projectile_velocity"] == pytest.approx(cube_coarse["projectile_velocity"], rel=0.15)
