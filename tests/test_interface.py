"""A uniform stress crosses an interface between bodies as it crosses the interior, with
`contact.surface: "layers"` (setup/surface.py): the flyer-plate stack without damage,
the plateau of the first particles behind each interface against the plateau well
inside the same body, in 1D and in the 3D column, for a dissimilar (Al/PMMA) and an
equal (Al/Al) pair. The plain penalty (`"particles"`) reads 6-30 % low there
(docs/decisions.md, Shock physics: *Surface points*)."""

import copy

import numpy as np
import pytest

from conftest import deck_from, example
from sphdmg.solver import run

pytestmark = pytest.mark.validation  # the lanes: tests/conftest.py

TOLERANCE = 0.01  # the issue's: within 1 % of the interior's plateau
INTERIOR = 1.5e-3  # the reference gauge's depth behind each face


def stack(spacing: float, dim: int = 1, window: str = "pmma", surface: str = "layers") -> dict:
    """The flyer-plate example without damage at `spacing`, 5 us, gauges on the first
    three particles behind the impact face and on each side of the target/window face,
    and one INTERIOR deep behind each."""
    d = copy.deepcopy(example("flyer_plate_1d.json" if dim == 1 else "flyer_plate_3d.json"))
    del d["bodies"]["target"]["damage"]
    d["bodies"]["window"]["material"] = window
    axis = 0 if dim == 1 else 2
    quantity = ("stress_xx", "stress_yy", "stress_zz")[axis]
    for body in d["bodies"].values():
        body["spacing"] = spacing
        if dim == 3:  # a column of 4 x 4 particles a layer, as the example
            body["geometry"]["max"][0] = body["geometry"]["max"][1] = 4 * spacing
    if dim == 3:
        d["boundaries"][1]["point"][0] = d["boundaries"][3]["point"][1] = 4 * spacing
    for c in d["contact"]:
        c["surface"] = surface

    def at(depth):
        return [depth] if dim == 1 else [1.5 * spacing, 1.5 * spacing, depth]

    gauges = {}
    for k in (1, 2, 3):
        gauges[f"impact{k}"] = {"body": "target", "at": at((k - 0.5) * spacing), "record": [quantity]}
        gauges[f"target{k}"] = {"body": "target", "at": at(10e-3 - (k - 0.5) * spacing), "record": [quantity]}
        gauges[f"window{k}"] = {"body": "window", "at": at(10e-3 + (k - 0.5) * spacing), "record": [quantity]}
    gauges["impact_interior"] = {"body": "target", "at": at(INTERIOR), "record": [quantity]}
    gauges["window_interior"] = {"body": "window", "at": at(10e-3 + INTERIOR), "record": [quantity]}
    gauges["target_interior"] = {"body": "target", "at": at(10e-3 - INTERIOR), "record": [quantity]}
    d["gauges"] = gauges
    d["time"]["end"] = 5e-6
    d["output"] = {"file": "interface.h5", "every": 1e-6}
    return d, quantity


def plateau(gauge, quantity) -> float:
    """The median over 0.5-1.0 us after the wave first reaches half the gauge's peak:
    the state behind the shock, before any release arrives."""
    t, s = gauge["time"], gauge[quantity]
    arrival = t[np.argmax(s < 0.5 * s.min())]
    window = (t > arrival + 0.5e-6) & (t < arrival + 1.0e-6)
    return float(np.median(s[window]))


def errors(result, quantity, face: str) -> list[float]:
    interior = plateau(result.gauges[f"{face}_interior"], quantity)
    return [plateau(result.gauges[f"{face}{k}"], quantity) / interior - 1 for k in (1, 2, 3)]


def _run(spacing, dim=1, window="pmma", surface="layers"):
    deck, quantity = stack(spacing, dim, window, surface)
    return run(deck_from(deck), write=False, progress=False), quantity


@pytest.fixture(scope="module")
def al_pmma_1d():
    return _run(1e-4)


@pytest.fixture(scope="module")
def al_pmma_1d_plain():
    return _run(1e-4, surface="particles")


def test_the_window_reads_the_interior_stress_from_its_first_particle(al_pmma_1d):
    result, quantity = al_pmma_1d
    off = errors(result, quantity, "window")
    assert max(map(abs, off)) < TOLERANCE, [f"{100 * e:+.2f} %" for e in off]


def test_the_impact_face_reads_it_from_the_second_particle(al_pmma_1d):
    result, quantity = al_pmma_1d
    off = errors(result, quantity, "impact")
    assert max(map(abs, off[1:])) < TOLERANCE, [f"{100 * e:+.2f} %" for e in off]


def test_surface_points_conserve_energy_as_the_plain_penalty_does(al_pmma_1d, al_pmma_1d_plain):
    """The surface contact is the gradient of the spring's potential: its drift over the
    impact is the plain penalty's, not the +1 % a force spread without a potential gave."""
    result, _ = al_pmma_1d
    plain, _ = al_pmma_1d_plain

    def drift(r):
        e = r.energy
        return (e["total"][-1] - e["total"][0]) / e["total"][0]

    assert abs(drift(result) - drift(plain)) < 2e-4, (drift(result), drift(plain))


def test_an_equal_pair_holds_it_on_both_sides():
    result, quantity = _run(1e-4, window="al6061")
    for face in ("window", "target"):
        off = errors(result, quantity, face)
        assert max(map(abs, off)) < TOLERANCE, (face, [f"{100 * e:+.2f} %" for e in off])


def test_the_3d_column_holds_it_as_the_bar_does():
    result, quantity = _run(1e-4, dim=3)
    window, impact = errors(result, quantity, "window"), errors(result, quantity, "impact")
    assert max(map(abs, window)) < TOLERANCE, [f"{100 * e:+.2f} %" for e in window]
    assert max(map(abs, impact[1:])) < TOLERANCE, [f"{100 * e:+.2f} %" for e in impact]


@pytest.mark.slow
@pytest.mark.parametrize("dim", [1, 3])
def test_the_same_holds_at_50_um(dim):
    result, quantity = _run(5e-5, dim=dim)
    window, impact = errors(result, quantity, "window"), errors(result, quantity, "impact")
    assert max(map(abs, window)) < TOLERANCE, [f"{100 * e:+.2f} %" for e in window]
    assert max(map(abs, impact[1:])) < TOLERANCE, [f"{100 * e:+.2f} %" for e in impact]


def test_the_plain_penalty_still_reads_low_where_the_layers_do_not(al_pmma_1d_plain):
    """What the option mends, measured: without it the first window particle is some
    20 % low (docs/decisions.md), so this module cannot pass by a plateau that no
    interface disturbs."""
    plain, quantity = al_pmma_1d_plain
    assert errors(plain, quantity, "window")[0] < -0.1
