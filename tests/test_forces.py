"""The force pass computes each pair once and adds it to both ends (core.forces);
here it is checked against the per-row sums of eqs. 15 and 18, written out again in
numpy, on a deformed, moving, partly damaged body with symmetry ghosts. The pass is
compiled with LLVM's SLP vectoriser (sphdmg._jit, `superword`), which numba leaves
off by default after miscompilations: this comparison is also the guard against one."""

import numpy as np

from conftest import deck_from, example
from sphdmg.core.forces import bond_forces
from sphdmg.core.kernel import norms, shape_and_slope
from sphdmg.solver import Simulation

DAMAGE = {"initiation": {"law": "cochran_banner", "spall_strength": "100 GPa"},
          "growth": {"law": "cochran_banner", "critical_damage": "0.01 mm"}}


def _disturbed_bar():
    deck = deck_from(example("elastic_bar_impact_3d.json"), **{
        "bodies.flyer.spacing": "0.5 mm", "bodies.target.spacing": "0.5 mm", "bodies.target.damage": DAMAGE,
        "viscosity": {"linear": 0.5, "quadratic": 1.0}})
    sim = Simulation(deck)
    s = sim.scene
    rng = np.random.default_rng(3)
    sim.state.x[:s.n] += 0.02 * s.h[:s.n, None] * rng.standard_normal((s.n, 3))
    sim.state.v[:s.n] += 20.0 * rng.standard_normal((s.n, 3))
    # the two bonds of a pair damaged differently, as a law reading material axes can
    # leave them between failures; some bonds broken, on both sides
    sim.state.damage[:] = np.where(rng.random(s.n_bonds) < 0.3, rng.random(s.n_bonds), 0.0)
    broken = rng.random(s.n_bonds) < 0.05
    sim.state.damage[broken] = 1.0
    sim.state.damage[s.reverse[broken & (s.reverse >= 0)]] = 1.0
    sim.correction.run()
    sim.compute_forces(1e-9)
    sim.state.supported[5] = False  # one particle without F: its pairs take F and density from the other end
    return sim


def _row_sums(sim):
    """(force, hourglass part, viscous heat, withheld part) of every real particle from its own row."""
    s = sim.scene
    n = s.n
    i = np.repeat(np.arange(n), np.diff(s.offsets))
    j = s.neighbours.astype(np.int64)
    w = sim.state.damage.copy()
    pair = s.reverse >= 0
    w[pair] = np.maximum(w[pair], sim.state.damage[s.reverse[pair]])
    keep = w < 1.0
    i, j, w, k = i[keep], j[keep], w[keep], np.nonzero(keep)[0]
    intact = 1.0 - w
    d = s.X[j] - s.X[i]
    VV = s.volume[i] * s.volume[j]
    g = (VV * s.gradient_weight[k])[:, None] * d
    t = np.einsum("kab,kb->ka", sim.state.M[i] + sim.state.M[j], g)
    J = sim.state.J
    rho = np.where(sim.state.supported & (J > 0), s.density / np.where(J > 0, J, 1.0), 0.0)
    act_i, act_j = rho[i] > 0, rho[j] > 0
    wi = np.where(act_i, np.where(act_j, 0.5, 1.0), 0.0)
    wj = 1.0 - wi
    both_dead = ~(act_i | act_j)
    x = sim.state.x[j] - sim.state.x[i]
    rsq = np.maximum((x * x).sum(1), 1e-24 * s.h[i] ** 2)
    e = (wi[:, None] * np.einsum("kab,kb->ka", sim.state.F[i], d) + wj[:, None] * np.einsum("kab,kb->ka", sim.state.F[j], d) - x)
    stiffness = (sim.params.hourglass_coefficient * 0.5 * (s.hourglass_modulus[i] + s.hourglass_modulus[j]) * intact * VV
                 * s.hourglass_weight[k])
    q = (-stiffness * (e * x).sum(1) / rsq)[:, None] * x
    a, b = sim.forces.viscosity
    approach = np.minimum(((sim.state.v[j] - sim.state.v[i]) * x).sum(1), 0.0)
    h = s.h[i]
    r = np.sqrt(rsq)
    den = rsq + 0.01 * h * h
    slope = np.array([shape_and_slope(z)[1] for z in r / h])
    dw_norm = np.array([norms(z, s.dim)[1] for z in h])
    c = (intact * s.density[i] * s.volume[i] * s.density[j] * s.volume[j] * dw_norm * slope * h * approach
         * (b * h * approach - a * 0.5 * (sim.state.sound_speed[i] + sim.state.sound_speed[j]) * den)
         / (den * den * (wi * rho[i] + wj * rho[j]) * r))
    c[both_dead] = 0.0
    q[both_dead] = 0.0
    p = c[:, None] * x

    def per_row(values):
        out = np.zeros((n,) + values.shape[1:])
        np.add.at(out, i, values)
        return out

    return (per_row(intact[:, None] * t + q + p), per_row(q), per_row(0.5 * c * approach), per_row(w[:, None] * t))


def test_each_pair_once_gives_the_per_row_sums_of_every_force_part():
    assert bond_forces.superword
    sim = _disturbed_bar()
    s = sim.scene
    assert s.n // s.slab_width >= 4, "the pass must run in several slabs of both parities"
    assert len(s.ghost_source) and (sim.state.damage[s.reverse >= 0] != sim.state.damage[s.reverse[s.reverse >= 0]]).any()
    bond_forces(sim.state.x, sim.state.v, s.X, s.volume, s.density, sim.state.J, sim.state.sound_speed, s.offsets, s.upper, s.neighbours,
                s.reverse, s.slab_width, sim.state.damage, s.gradient_weight, s.hourglass_weight, s.h, s.dim, s.n, sim.state.M,
                sim.state.F, sim.state.supported, s.hourglass_modulus, sim.params.hourglass_coefficient, *sim.forces.viscosity, sim.state.force,
                sim.state.hourglass_force, sim.state.viscous_heat, sim.state.withheld_force)
    computed = (sim.state.force, sim.state.hourglass_force, sim.state.viscous_heat, sim.state.withheld_force)
    for name, got, expected in zip(("force", "hourglass", "heat", "withheld"), computed, _row_sums(sim)):
        assert np.abs(expected).max() > 0, name
        # sums in another order: round-off of the largest term
        assert np.allclose(got, expected, rtol=0, atol=1e-12 * np.abs(expected).max()), name
