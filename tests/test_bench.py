"""`sphdmg bench` on a tiny scene: what it reports adds up (no timing asserted)."""

import json
import subprocess
import sys

import numpy as np
import pytest


def _bench(tmp_path, *args):
    return subprocess.run([sys.executable, "-m", "sphdmg", "bench", "-o", str(tmp_path), *args],
                          capture_output=True, text=True)


@pytest.mark.validation  # `sphdmg bench` in a subprocess
def test_bench_reports_consistent_figures(tmp_path):
    out = _bench(tmp_path, "--sizes", "4", "--threads", "1", "--steps", "2", "--only", "throughput,damage_cost")
    assert out.returncode == 0, out.stderr
    result = json.loads((tmp_path / "bench.json").read_text())
    (row,) = result["throughput"]
    assert row["particle_steps_per_s"] * row["wall_s"] == pytest.approx(row["particles"] * 2)
    assert sum(row["stage_share"].values()) == pytest.approx(1.0)
    assert 0 < row["bytes_per_particle"] < 1e5
    cost = result["damage_cost"]
    assert cost["all"]["damaging_bonds"] == cost["all"]["bonds"]
    assert cost["never"]["damaging_bonds"] == 0
    assert "damage" not in cost["none"]["stage_share"]  # no laws, no stage
    assert "damage stage" in out.stdout


@pytest.mark.validation  # `sphdmg bench` in subprocesses
def test_bench_bad_options_exit_2(tmp_path):
    out = _bench(tmp_path, "--sizes", "ten")
    assert out.returncode == 2
    assert out.stderr.strip() == "error: --sizes: expected positive integers separated by commas, got 'ten'"
    out = _bench(tmp_path, "--only", "speed")
    assert out.returncode == 2
    assert out.stderr.strip() == ("error: --only: unknown case(s) speed; expected some of throughput, damage_cost, "
                                  "startup, impacts, lammps, accuracy, studies")
    out = _bench(tmp_path, "--problems", "taylor")
    assert out.returncode == 2
    assert out.stderr.strip() == ("error: --problems: unknown problem(s) taylor; expected some of elastic_impact, "
                                  "flyer_plate, oscillating_plate")


def test_front_check_marks_a_default_beaten_in_both_error_and_time():
    from sphdmg.tools.bench.accuracy import Point, front_check

    points = [Point("p", "coarse", "default", 0.10, 1.0), Point("p", "coarse", "other", 0.08, 0.9),
              Point("p", "fine", "default", 0.05, 2.0), Point("p", "fine", "other", 0.06, 1.5),
              Point("p", "finest", "other", 0.03, 4.0)]
    checks = front_check(points)
    assert checks["p coarse"]["on_front"] is False
    assert checks["p coarse"]["excess"] == pytest.approx(0.10 / 0.08 - 1)
    assert checks["p fine"]["on_front"] is True  # the faster run is less accurate, the more accurate one slower
    assert checks["p fine"]["excess"] == pytest.approx(0.0)


def test_front_check_counts_a_run_within_the_timing_noise_as_no_slower():
    from sphdmg.tools.bench.accuracy import TIME_TIE, Point, front_check

    tie = 1.0 + 0.5 * TIME_TIE
    points = [Point("p", "coarse", "default", 0.10, 1.0), Point("p", "coarse", "other", 0.08, tie),
              Point("p", "fine", "default", 0.05, 2.0), Point("p", "fine", "other", 0.04, 2.0 * (1 + 2 * TIME_TIE))]
    checks = front_check(points)
    assert checks["p coarse"]["on_front"] is False
    assert checks["p fine"]["on_front"] is True


def test_the_shipped_resolutions_are_the_example_decks_own():
    from sphdmg.tools.bench.accuracy import RESOLUTIONS, SHIPPED, _load, _spacing_overrides

    for problem, label in SHIPPED.items():
        deck = _load(problem, [])
        at_label = _load(problem, _spacing_overrides(problem, RESOLUTIONS[problem][label]))
        assert [b.spacing for b in deck.bodies.values()] == pytest.approx([b.spacing for b in at_label.bodies.values()])


def test_the_impact_cases_coarsen_the_examples_as_their_tests_do():
    """`bench --only impacts` times the impact examples coarsened (a few particles
    through the plate, or the sphere's panel cut down), the projectile half a spacing
    above the target: the decks the CI tests run."""
    from sphdmg.deck.load import parse_deck
    from sphdmg.setup.scene import build_scene
    from sphdmg.tools.bench.speed import IMPACTS, SPHERE_CI_SIDE

    from conftest import EXAMPLES

    layers = {"cube_plate_impact.json": 3, "ball_cross_ply_impact.json": 4, "sphere_laminate_impact.json": 8}
    assert set(IMPACTS) == set(layers)
    for name, (coarsened, _) in IMPACTS.items():
        scene = build_scene(parse_deck(coarsened(EXAMPLES)))
        target = next(b for b in ("plate", "panel") if b in scene.body_names)
        plate = scene.body[: scene.n] == scene.body_names.index(target)
        z = scene.X[: scene.n, 2]
        spacing = 2 * z[plate].min()
        assert len(np.unique(np.round(z[plate] / spacing, 6))) == layers[name], name
        gap = z[~plate].min() - z[plate].max()  # particle centres: half a spacing gap plus one spacing
        if target == "plate":
            assert gap == pytest.approx(1.5 * spacing, rel=0.05), name
        else:  # the sphere's surface is half a spacing above; its lattice puts its lowest particle lower
            assert spacing < gap < 1.5 * spacing, name  # not touching yet: contact reaches a spacing
            x = scene.X[: scene.n][plate, 0]
            assert x.max() - x.min() + spacing == pytest.approx(SPHERE_CI_SIDE, abs=0.5 * spacing)


def test_an_option_the_solver_stops_is_reported_unstable_and_beats_nothing(monkeypatch):
    """The oscillating plate with hourglass 50 trips the energy guard at H/6; the case
    must say so and go on, not end the bench with a traceback."""
    import sphdmg.solver
    from sphdmg.solver.guards import GuardError
    from sphdmg.tools.bench import accuracy

    def stopped(deck, **_):
        raise GuardError("step 41680 (t = 0.401236 s): the hourglass term gave the motion 0.0169 J\nmore")

    monkeypatch.setattr(sphdmg.solver, "run", stopped)
    p = accuracy.measure("oscillating_plate", "H/6", "hourglass 50")
    assert p.error == float("inf") and p.wall_s >= 0.0
    assert p.stopped == "step 41680 (t = 0.401236 s): the hourglass term gave the motion 0.0169 J"
    checks = accuracy.front_check([accuracy.Point("oscillating_plate", "H/6", "default", 0.026, 6.0), p])
    assert checks["oscillating_plate H/6"]["on_front"] is True
    assert checks["oscillating_plate H/6"]["excess_here"] == 0.0


def test_the_impact_scenes_coarsen_any_symmetric_stacking_keeping_its_group():
    from sphdmg.tools.bench.speed import _stacking_of

    assert [_stacking_of("[0/90]2s", 4), _stacking_of("[0/90]2s", 8)] == ["[0/90]s", "[0/90]2s"]
    assert [_stacking_of("[-45/0/45/90]3s", 8), _stacking_of("[-45/0/45/90]s", 24)] == ["[-45/0/45/90]s",
                                                                                       "[-45/0/45/90]3s"]
    with pytest.raises(ValueError, match=r"cannot make the stacking '\[0/90\]2s' 6 plies"):
        _stacking_of("[0/90]2s", 6)
