"""The damage stage's own bookkeeping: bond areas that mean the same in every
dimension, lost support that leaves no spurious force, a scene without
damage that never enters the stage, and rows skipped only where no bond can
initiate."""

import numpy as np
import pytest

from conftest import EXAMPLES, cracking_block, deck_from, example
from sphdmg.core.damage import lattice_area_scale, tension_bounds
from sphdmg.core.drivers import drivers
from sphdmg.hookspecs import Q, jit
from sphdmg.io.checkpoint import load_checkpoint, read_checkpoint, write_checkpoint
from sphdmg.setup.laws import compile_damage
from sphdmg.setup.scene import build_scene
from sphdmg.solver import Simulation
from sphdmg.state import FORMAT_VERSION
from sphdmg.tools.bench.speed import impact_deck


def _block(dim, cells, damage=True, spacing=1e-4, **extra):
    """A block of `cells` particles along each axis (or a tuple, one count per axis)."""
    size = [c * spacing for c in (cells if isinstance(cells, tuple) else (cells,) * dim)]
    body = {"material": "al", "spacing": spacing, "geometry": {"type": "box", "min": [0.0] * dim, "max": size}}
    if damage:
        body["damage"] = {"initiation": {"law": "cochran_banner", "spall_strength": "1.2 GPa"},
                          "growth": {"law": "cochran_banner", "critical_damage": "0.007 mm"}}
    return deck_from({
        "title": "block", "dimension": dim, "kernel": {"h_factor": 1.3}, "time": {"end": 1e-7},
        "materials": {"al": {"model": "linear_elastic", "density": 2700, "youngs_modulus": "70 GPa",
                             "poisson_ratio": 0.3}},
        "bodies": {"block": body}, "output": {"file": "block.h5"}, **extra})


def _axis_bond_opening_length(dim):
    """V_i / Q.AREA of the centre particle's bond to its first neighbour along x."""
    sim = Simulation(_block(dim, 9))
    s = sim.scene
    centre = np.argmin(np.linalg.norm(s.X[: s.n, :dim] - 4.5e-4, axis=1))
    for k in range(s.offsets[centre], s.offsets[centre + 1]):
        d = s.X[s.neighbours[k]] - s.X[centre]
        if abs(d[0] - 1e-4) < 1e-9 and np.linalg.norm(d[1:]) < 1e-9:
            return s.volume[centre] / sim.state.bond_area[k]
    raise AssertionError("no axis bond")


def test_void_opening_is_the_same_length_in_1d_2d_and_3d():
    """dV / Q.AREA for the same volumetric strain is the same opening whatever the
    dimension, so Cochran-Banner's w_crit is one number for 1D and 3D decks."""
    one = _axis_bond_opening_length(1)
    assert _axis_bond_opening_length(2) == pytest.approx(one, rel=1e-6)  # areas are float32
    assert _axis_bond_opening_length(3) == pytest.approx(one, rel=1e-6)


def test_lattice_factor_is_one_in_1d_and_counts_bonds_in_3d():
    assert lattice_area_scale(1, 1.3) == 1.0
    # sum over the lattice shells within 2h = 2.6 spacings, worked by hand: 9.13 / 2.59
    assert lattice_area_scale(3, 1.3) == pytest.approx(3.44, abs=0.01)


def test_a_particle_without_support_is_not_pulled_by_hourglass_springs():
    """F = 0 at a particle that lost its support; the hourglass prediction must not
    use it, or the springs would pull its neighbours onto it."""
    sim = Simulation(_block(3, 6, damage=False))
    lost = 40
    sim.state.supported[lost] = False
    sim.state.Linv[lost] = 0.0
    sim.compute_forces()
    scale = np.abs(sim.state.force).max() + 1e-30
    assert np.abs(sim.state.hourglass_force).max() <= 1e-12 * max(scale, 1.0)


def test_a_scene_without_damage_never_runs_the_damage_stage():
    sim = Simulation(_block(3, 4, damage=False))
    for _ in range(5):
        sim.step(sim.stable_dt())
    assert sim.damage_stage.calls == 0
    with_laws = Simulation(_block(3, 4))
    for _ in range(5):
        with_laws.step(with_laws.stable_dt())
    assert with_laws.damage_stage.calls == 5  # once a step, not for the forces of setup


def test_contact_time_step_shrinks_with_the_most_crowded_particle():
    """Rubble can press one particle from all sides: the contact springs' stability
    limit falls as 1/sqrt(contacts) once a particle has more than a flat face gives."""
    sim = Simulation(_block(3, 4))  # damage laws: the block touches its own fragments
    sim.timestep.hourglass_limit = np.inf  # look at the contact bound alone
    face = sim.timestep.spring_dt(sim.state.touching)
    sim.state.touching[0] = 16  # four times the 4 contacts of a particle on a flat face
    assert sim.timestep.spring_dt(sim.state.touching) == pytest.approx(face / 2, rel=1e-12)


def test_a_particle_that_loses_its_support_leaves_all_its_bonds():
    """Debris keeps no bond (it meets its old neighbours through contact); its
    neighbours keep their support and lose only the bond to it."""
    sim = Simulation(_block(3, 6))
    s = sim.scene
    p = int(np.argmin(np.linalg.norm(s.X[: s.n] - 3e-4, axis=1)))  # an interior particle
    row = np.arange(s.offsets[p], s.offsets[p + 1])
    cut = row[: int(0.95 * len(row))]  # fewer than 10 % of its bonds left: no support
    for k in (*cut, *s.reverse[cut]):
        sim.state.damage[k] = 1.0
        sim.state.failed[k] = True
    sim.damage_stage.update_bond_set()
    assert not sim.state.supported[p]
    assert np.all(sim.state.damage[row] == 1.0) and np.all(sim.state.damage[s.reverse[row]] == 1.0)
    assert sim.state.supported[: s.n].sum() == s.n - 1
    others = np.ones(s.n_bonds, bool)
    others[row] = others[s.reverse[row]] = False
    assert np.all(sim.state.damage[others] == 0.0)


def test_the_work_damaged_bonds_withhold_is_booked_as_damage_energy():
    """A half-damaged bond transmits half its force while F (and the strain energy)
    still counts it whole; the balance closes only with that work booked."""
    sim = Simulation(_block(1, 20))
    s = sim.scene
    centre = s.X[: s.n, 0] - 1e-3
    for i in np.where(np.abs(centre) < 2.5e-4)[0]:
        sim.state.damage[s.offsets[i]: s.offsets[i + 1]] = 0.5
    sim.state.v[: s.n, 0] = 20.0 * centre / 1e-3  # stretched from the centre out
    sim.compute_forces()
    sim.damage_work.last = sim.integration.power(sim.state.withheld_force)
    start = sim.measure_energy().total
    for _ in range(200):
        sim.step(sim.stable_dt())
    e = sim.measure_energy()
    # measured: damage 1.86 J of 359 J; the balance closes to 0.13 J with it, 1.73 J without
    assert abs(e.damage) > 0.003 * start
    assert abs(e.total - start) < 0.1 * abs(e.damage)


def test_two_particles_pressed_onto_one_point_give_finite_forces():
    """Rubble can drive a particle onto another: the viscous and hourglass terms,
    which divide by the current bond length, must not turn that into 0/0."""
    sim = Simulation(_block(3, 4, viscosity={"linear": 0.5, "quadratic": 1.0}))
    s = sim.scene
    j = s.neighbours[s.offsets[0]]
    sim.state.x[j] = sim.state.x[0]
    sim.state.v[0, 0] = 10.0
    sim.compute_forces()
    assert np.isfinite(sim.state.force).all()


def test_both_directions_of_a_bond_grow_the_same_damage():
    """Row i and row j each grow their own copy of bond ij; near a surface L_i and L_j
    differ, and with |A_ij| alone the two copies drifted apart (by 0.6 in the 3D
    flyer-plate column), so the pair forces stopped cancelling. The area is the
    larger of the two ends', so the copies agree to the bit."""
    size = 6 * 1e-4
    body = {"material": "al", "spacing": 1e-4, "geometry": {"type": "box", "min": [0.0] * 3, "max": [size] * 3},
            "velocity": {"type": "linear", "axis": 2, "from": "-20 m/s", "to": "20 m/s"},
            "damage": {"initiation": {"law": "cochran_banner", "spall_strength": "1 Pa"},
                       "growth": {"law": "cochran_banner", "critical_damage": "1 um"}}}
    sim = Simulation(deck_from({
        "title": "stretched block", "dimension": 3, "kernel": {"h_factor": 1.3}, "time": {"end": 1e-7},
        "materials": {"al": {"model": "linear_elastic", "density": 2700, "youngs_modulus": "70 GPa",
                             "poisson_ratio": 0.3}},
        "bodies": {"block": body}, "output": {"file": "block.h5"}}))
    for _ in range(20):
        sim.step(sim.stable_dt())
    s = sim.scene
    partial = (sim.state.damage > 0.0) & (sim.state.damage < 1.0)
    assert partial.sum() > 1000
    assert np.array_equal(sim.state.damage, sim.state.damage[s.reverse])
    momentum = (s.mass[:, None] * sim.state.v[: s.n]).sum(axis=0)
    assert np.abs(momentum).max() < 1e-12 * np.abs(s.mass[:, None] * sim.state.v[: s.n]).sum()


def test_a_plane_is_cut_once_every_bond_across_it_has_failed():
    """sphdmg.analysis.spall on a 3 x 3 x 10 block (support 2.6 spacings): the plane
    between layers 4 and 5 is crossed by the bonds from layers 3-4 to 5-6, and is a
    cut only when all of them have failed; the planes beside it, crossed also by
    bonds that stay, are not."""
    from sphdmg.analysis.spall import crossing_bonds, cut_planes

    sim = Simulation(_block(3, (3, 3, 10), damage=False))
    planes = np.arange(1, 10) * 1e-4
    crossing = crossing_bonds(sim.scene, "block", 2, planes)
    middle = 4  # the plane at z = 5e-4
    assert len(cut_planes(sim.state.damage, crossing)) == 0
    sim.state.damage[crossing[middle][:-1]] = 1.0
    assert len(cut_planes(sim.state.damage, crossing)) == 0
    sim.state.damage[crossing[middle]] = 1.0
    assert cut_planes(sim.state.damage, crossing).tolist() == [middle]


def test_tension_bounds_are_never_below_the_largest_principal_stress():
    rng = np.random.default_rng(11)
    sigma = rng.normal(0.0, 1e8, (2000, 3, 3))
    sigma[:1000] = 0.5 * (sigma[:1000] + sigma[:1000].transpose(0, 2, 1))
    sigma[1000:1010] = np.diag([-3e8, 1e8, 2e8])  # diagonal: the bound is the largest eigenvalue itself
    bound = np.empty(len(sigma))
    tension_bounds(sigma, len(sigma), bound)
    largest = np.linalg.eigvalsh(0.5 * (sigma + sigma.transpose(0, 2, 1)))[:, -1]
    assert np.all(bound >= largest - 1e-12 * np.abs(sigma).max())  # eigvalsh round-off
    assert np.allclose(bound[1000:1010], 2e8, rtol=1e-15)


@jit
def counting_traction_index(q, params):
    """Cochran-Banner's criterion that also counts its calls in params[1] (serial builds only)."""
    params[1] += 1.0
    return q[Q.TRACTION] / params[0]


def _with_and_without_screen(deck, end, count_calls):
    runs, calls = [], []
    for screened in (True, False):
        scene = build_scene(deck)
        laws = compile_damage(deck, scene)
        assert all(law.screened for law in laws)
        for law in laws:
            law.screened = screened
            if count_calls:
                law.driver = drivers(counting_traction_index, law.growth, law.rule, weakened=len(law.weakness) > 0)
                law.criterion_params = np.array([law.criterion_params[0], 0.0])
        sim = Simulation(deck, scene, damage_laws=laws)
        while sim.time < end:
            sim.step(sim.stable_dt())
        runs.append(sim)
        calls.append(sum(law.criterion_params[1] for law in sim.damage_laws) if count_calls else None)
    return runs, calls


@pytest.mark.validation  # two whole runs, compared
@pytest.mark.parametrize("scene", ["flyer plate 1D", "flyer plate 1D, weakened", "cracking block 3D",
                                   "ball on a cross-ply plate", "cube on a brittle plate"])
def test_skipping_rows_that_cannot_initiate_changes_nothing(scene):
    """The 1D flyer plate spalls late, after most rows have been skipped in
    compression; the block cracks at once, beside a slab that presses it. Weakened:
    the target with Weibull scatter and a weak spot of 0.8 beside the spall plane,
    where the screen's bound must count the row's weakest neighbour. The ball's
    plate is screened by Chang-Chang's row bound (its first bond fails at 2.7 us,
    and 4 us is some 400 bonds broken in every mode's direction). The cube's plate is
    screened at its rows' neighbours' largest principal stress: from 3.5 us on, the
    peak under the cube lets every row past the bound at the scene's largest (measured:
    99.9-100 % of the rows in the last 20 steps to 4.5 us)."""
    if scene == "ball on a cross-ply plate":
        deck, end = deck_from(impact_deck(EXAMPLES, "ball_cross_ply_impact.json", 4)), 4e-6
    elif scene == "cube on a brittle plate":
        deck, end = deck_from(impact_deck(EXAMPLES, "cube_plate_impact.json", 3)), 4.5e-6
    elif scene.startswith("flyer plate 1D"):
        deck = example("flyer_plate_1d.json")
        if scene.endswith("weakened"):
            deck["bodies"]["target"]["damage"].update(
                weak_spots=[{"region": {"min": ["5.2 mm"], "max": ["5.6 mm"]}, "factor": 0.8}],
                scatter={"distribution": "weibull", "modulus": 12, "seed": 2})
        deck = deck_from(deck, **{"bodies.flyer.spacing": "100 um", "bodies.target.spacing": "100 um",
                                  "bodies.window.spacing": "100 um"})
        end = 4e-6  # spall at 3.1 us
    else:
        deck, end = cracking_block(), 2e-7
    # the 1D bar runs the serial builds, where the criterion can count its calls
    one_d = scene.startswith("flyer plate 1D")
    (screened, full), (calls_screened, calls_full) = _with_and_without_screen(deck, end, one_d)
    assert (full.state.damage >= 1.0).sum() > 0, "the run must break bonds"
    assert np.array_equal(screened.state.damage, full.state.damage)
    assert np.array_equal(screened.state.damaging, full.state.damaging)
    assert np.array_equal(screened.state.x, full.state.x)
    assert np.array_equal(screened.state.bond_mode, full.state.bond_mode)
    if one_d:
        # a skipped row costs one criterion call, a checked one a call per pair (to its
        # 2-3 higher neighbours in 1D), so this is most rows skipped in most steps
        # (measured 0.54; 1 with the screen off)
        assert calls_screened < 0.7 * calls_full, (calls_screened, calls_full)


@pytest.mark.parametrize("scene", ["flyer plate 1D", "cracking block 3D"])
def test_growing_each_pair_once_grows_both_bonds_as_each_would(scene):
    """Laws that read nothing seen from one end grow each pair from its lower row and
    copy it to the other (core.damage_template); with every bond grown on its own the
    run must be the same."""
    if scene == "flyer plate 1D":
        deck = deck_from(example("flyer_plate_1d.json"), **{"bodies.flyer.spacing": "100 um",
                                                              "bodies.target.spacing": "100 um",
                                                              "bodies.window.spacing": "100 um"})
        end = 4e-6
    else:
        deck, end = cracking_block(), 2e-7
    runs = []
    for pairs_once in (True, False):
        sim = Simulation(deck)
        assert all(law.pairs_once for law in sim.damage_laws)
        for law in sim.damage_laws:
            law.pairs_once = pairs_once
        while sim.time < end:
            sim.step(sim.stable_dt())
        runs.append(sim)
    once, each = runs
    growing = (each.state.damage > 0) & (each.state.damage < 1)
    assert (each.state.damage >= 1.0).any() and growing.any(), "bonds must grow and fail"
    assert np.array_equal(once.state.damage, each.state.damage)
    # with pairs_once the state lives in a pair's lower copy, and checkpoints write both
    once.checkpoint()
    assert np.array_equal(once.state.persistent()["bond_state"], each.state.bond_state)
    assert np.array_equal(once.state.x, each.state.x)


def test_a_run_restored_while_bonds_grow_goes_on_as_the_one_not_stopped(tmp_path):
    """The 1D flyer plate stopped at 3.3 us, with its spall bonds growing (the first
    fails at 3.06 us), its checkpoint written and read back into a new simulation,
    and run on to 4 us, steps the same as the run not stopped, to the bit. Restoring once grew every damaging bond
    by the volume change from J = 1 (damage off by 0.30), rebuilt the pressure with
    the step's viscous heat in it, and took the viscous force with the end-of-step
    velocity (forces off by 5e6 N)."""
    deck = deck_from(example("flyer_plate_1d.json"))
    whole = Simulation(deck)
    while whole.time < 3.3e-6:
        whole.step(whole.stable_dt())
    growing = (whole.state.damage > 0) & (whole.state.damage < 1)
    assert growing.any() and (whole.state.damage >= 1).any(), "the checkpoint must fall while bonds grow"
    path = tmp_path / "stopped.checkpoint.h5"  # through the file
    attrs = {**whole.checkpoint(), "energy_initial": 0.0, "first_dt": 1e-9}  # the run loop's own two
    write_checkpoint(path, whole.state, attrs, snapshots=1, result_file="stopped.h5", deck_json="{}",
                     gauges={}, energy={})
    restored = Simulation(deck)
    checkpoint = read_checkpoint(path)
    loaded = load_checkpoint(checkpoint, restored.state)
    assert checkpoint.attrs["format_version"] == FORMAT_VERSION and restored.time == whole.time
    restored.restore(checkpoint.attrs, loaded)
    assert np.array_equal(restored.state.force, whole.state.force) and np.array_equal(restored.state.sigma, whole.state.sigma)
    for sim in (whole, restored):
        while sim.time < 4e-6:
            sim.step(sim.stable_dt())
    assert restored.step_count == whole.step_count
    for name in ("damage", "bond_state", "x", "v", "sigma", "material_state"):
        assert np.array_equal(getattr(restored.state, name), getattr(whole.state, name)), name


def test_a_checkpoint_of_format_2_without_failure_modes_still_restores(tmp_path):
    """Format 3 added the failure modes of bonds and particles (since_version 3): a
    checkpoint written before has neither, and restores with the modes as built (none)."""
    import h5py

    deck = deck_from(example("flyer_plate_1d.json"), **{"bodies.flyer.spacing": "100 um",
                                                          "bodies.target.spacing": "100 um",
                                                          "bodies.window.spacing": "100 um"})
    sim = Simulation(deck)
    while not sim.state.damaging.any():
        sim.step(sim.stable_dt())
    assert (sim.state.bond_mode > 0).any() and (sim.state.failure_mode > 0).any()
    path = tmp_path / "old.checkpoint.h5"
    attrs = {**sim.checkpoint(), "energy_initial": 0.0, "first_dt": 1e-9}
    write_checkpoint(path, sim.state, attrs, snapshots=1, result_file="old.h5", deck_json="{}", gauges={}, energy={})
    with h5py.File(path, "a") as f:
        del f["fields/bond_mode"], f["fields/failure_mode"]
        f.attrs["format_version"] = 2
    restored = Simulation(deck)
    loaded = load_checkpoint(read_checkpoint(path), restored.state)
    assert "damage" in loaded and not {"bond_mode", "failure_mode"} & loaded
    assert np.array_equal(restored.state.damaging, sim.state.damaging)
    assert not restored.state.bond_mode.any() and not restored.state.failure_mode.any()
    with h5py.File(path, "a") as f:  # a format-3 checkpoint must hold them
        f.attrs["format_version"] = 3
    with pytest.raises(ValueError, match="holds no 'bond_mode'"):
        load_checkpoint(read_checkpoint(path), Simulation(deck).state)


def _every_bond_shared(partner, damage, failed):
    """The larger damage and either flag of each pair, computed over every bond."""
    paired = partner >= 0
    shared_damage, shared_failed = damage.copy(), failed.copy()
    shared_damage[paired] = np.maximum(damage[paired], damage[partner[paired]])
    shared_failed[paired] |= failed[partner[paired]]
    return shared_damage, shared_failed


def _every_row_detached(offsets, neighbours, lost, damage, failed):
    rows = np.repeat(np.arange(len(offsets) - 1), np.diff(offsets))
    cut = (damage < 1.0) & (lost[rows] | lost[neighbours])
    detached_damage, detached_failed = damage.copy(), failed.copy()
    detached_damage[cut], detached_failed[cut] = 1.0, True
    return detached_damage, detached_failed, int(cut.sum())


@pytest.mark.validation  # three runs through their fractures
@pytest.mark.parametrize("scene", ["3D flyer-plate column", "ball on a cross-ply plate", "snapping bar 3D"])
def test_the_stage_visits_only_the_rows_a_failure_can_change(scene):
    """The stage shares damage between the two bonds of a pair from the rows in which
    the drivers saw a bond fail or grow only, updates the bond set from the rows with
    a failed bond it finds from those, and detaches lost particles from their own and
    their neighbours' rows only: at every call, the same damage and flags, to the bit,
    as a pass over every bond, and every row with a failed bond among those the update
    is given. The column has Cochran-Banner growth and mirror images
    across four planes, the ball Chang-Chang (one-sided) and two planes, the bar a
    cascade of particles losing their support."""
    from conftest import flyer_plate_pair
    from test_conservation import _snapping_bar
    if scene == "3D flyer-plate column":
        deck, end = deck_from(flyer_plate_pair(1e-4)[1]), 3.6e-6
    elif scene == "ball on a cross-ply plate":
        deck, end = deck_from(impact_deck(EXAMPLES, "ball_cross_ply_impact.json", 4)), 6e-6
    else:
        deck, end = _snapping_bar(0.3, 3), 4e-6
    sim = Simulation(deck)
    s, stage = sim.scene, sim.damage_stage
    partner = s.damage_partner
    paired = partner >= 0
    assert np.array_equal(partner[partner[paired]], np.flatnonzero(paired)), "the partners must pair off"
    calls = {"share": 0, "detach": 0, "update": 0}
    share, detach, update = stage._symmetrise, stage._detach, stage.update_bond_set

    def checked_share(rows, offsets, partner, damage, failed):
        expected = _every_bond_shared(partner, damage, failed)
        share(rows, offsets, partner, damage, failed)
        assert np.array_equal(damage, expected[0]) and np.array_equal(failed, expected[1])
        calls["share"] += 1

    def checked_detach(rows, offsets, neighbours, lost, damage, failed):
        expected = _every_row_detached(offsets, neighbours, lost, damage, failed)
        count = detach(rows, offsets, neighbours, lost, damage, failed)
        assert np.array_equal(damage, expected[0]) and np.array_equal(failed, expected[1]) and count == expected[2]
        calls["detach"] += 1
        return count

    def checked_update(rows, reweighted=None):
        failing = np.zeros(s.n, bool)
        stage._rows_with(np.arange(s.n), s.offsets, sim.state.failed, failing)
        assert np.isin(np.flatnonzero(failing), rows).all()
        calls["update"] += 1
        update(rows, reweighted)

    stage._symmetrise, stage._detach, stage.update_bond_set = checked_share, checked_detach, checked_update
    while sim.time < end:
        sim.step(sim.stable_dt())
    assert calls["share"] > 0 and calls["update"] > 0, "bonds must fail"
    if scene == "snapping bar 3D":
        assert calls["detach"] > 0, "particles must lose their support"
