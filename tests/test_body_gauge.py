"""Body gauges: a whole body's net force, centre-of-mass velocity and position every
step. On a projectile the net force is the contact force, and what the impact tests
and pictures read as the force against time.

Unit: the readings against hand sums over made-up forces and positions. End to end
(validation): a steel ball bouncing off an elastic cross-ply plate; velocity Verlet
changes a body's momentum by the trapezoidal rule of its net force, so the recorded
force integrated over the recorded times is the momentum the ball lost, to round-off,
and the velocity is the momentum over the mass. The deck's refusal names the field."""

import json

import numpy as np
import pytest

from conftest import EXAMPLES, deck_from
from sphdmg.io.recorder import Recorder
from sphdmg.setup.scene import build_scene
from sphdmg.solver.run import run
from sphdmg.tools.bench.speed import impact_deck

RECORD = ["force_z", "velocity_z", "position_z", "force_x"]


def bouncing_ball(end: float = 4e-6) -> dict:
    """The CI ball on the cross-ply plate without damage: the ball touches from about
    0.3 us; the whole ball recorded."""
    d = impact_deck(EXAMPLES, "ball_cross_ply_impact.json", 4)
    del d["bodies"]["plate"]["damage"]
    d["time"]["end"] = end
    d["gauges"] = {"ball": {"type": "body", "body": "ball", "record": RECORD}}
    return d


class _State:
    def __init__(self, scene, rng):
        self.time = 0.0
        self.force = rng.normal(size=(scene.n_total, 3))
        self.v = rng.normal(size=(scene.n_total, 3))
        self.x = scene.X + rng.normal(scale=1e-4, size=scene.X.shape)


def test_the_readings_are_the_bodys_sums_and_mass_weighted_means():
    scene = build_scene(deck_from(bouncing_ball()))
    state = _State(scene, np.random.default_rng(3))
    recorder = Recorder(scene, (), None, "{}", scene.dim, damage=False)
    recorder.sample_gauges(state)
    read = {q: v[0] for q, v in recorder.gauges["ball"].items()}
    ball = np.nonzero(scene.body[: scene.n] == scene.body_names.index("ball"))[0]
    m = scene.mass[ball]
    assert read["force_z"] == pytest.approx(state.force[ball, 2].sum(), rel=1e-12)
    assert read["force_x"] == pytest.approx(state.force[ball, 0].sum(), rel=1e-12)
    assert read["velocity_z"] == pytest.approx(m @ state.v[ball, 2] / m.sum(), rel=1e-12)
    assert read["position_z"] == pytest.approx(m @ state.x[ball, 2] / m.sum(), rel=1e-12)


@pytest.mark.validation  # a run of 4 us
def test_the_recorded_force_integrates_to_the_momentum_the_ball_lost():
    result = run(deck_from(bouncing_ball()), write=False, progress=False)
    g = result.gauges["ball"]
    t, force, velocity = g["time"], g["force_z"], g["velocity_z"]
    scene = build_scene(deck_from(bouncing_ball()))
    mass = scene.mass[: scene.n][scene.body[: scene.n] == scene.body_names.index("ball")].sum()
    assert velocity[0] == pytest.approx(-100.0, rel=1e-12)
    assert force.max() > 1e3, "the ball must touch the plate"
    impulse = np.sum(0.5 * (force[1:] + force[:-1]) * np.diff(t))
    assert impulse == pytest.approx(mass * (velocity[-1] - velocity[0]), rel=1e-9)


def test_a_body_gauge_of_no_body_names_its_field(tmp_path, capsys):
    from sphdmg import cli

    d = bouncing_ball()
    d["gauges"]["ball"]["body"] = "sphere"
    d["output"] = {"file": str(tmp_path / "out.h5")}
    path = tmp_path / "deck.json"
    path.write_text(json.dumps(d))
    assert cli.main(["validate", str(path)]) == 2
    assert capsys.readouterr().err == (f"invalid deck {path}:\n"
                                       "  gauges.ball.body: unknown body 'sphere'; defined: plate, ball\n")


@pytest.mark.parametrize("record, line", [
    # a body, no position and the force: a body gauge that lost its type
    (["force_z", "velocity_z"], "gauges.ball.type: required field is missing"),
    # what a particle gauge records too: a particle gauge that lost its position
    (["velocity_z"], "gauges.ball.at: required field is missing"),
])
def test_a_gauge_without_its_type_is_told_what_it_lacks(tmp_path, capsys, record, line):
    """Found by the slow lane's mutated decks: without its type a body gauge was read as a
    particle gauge, and the messages named `at` and every quantity but the missing type."""
    from sphdmg import cli

    d = bouncing_ball()
    del d["gauges"]["ball"]["type"]
    d["gauges"]["ball"]["record"] = record
    d["output"] = {"file": str(tmp_path / "out.h5")}
    path = tmp_path / "deck.json"
    path.write_text(json.dumps(d))
    assert cli.main(["validate", str(path)]) == 2
    assert capsys.readouterr().err == f"invalid deck {path}:\n  {line}\n"
