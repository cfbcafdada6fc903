"""The stages of a step, one class each, in the order the step runs them
(docs/architecture.md §2.6):

    Integration.kick, constraints, drift         (velocity Verlet, first half)
    Ghosts.kinematics                            symmetry ghosts take their images' x, v
    DeformationAndStress                         F, J, stress, P L^-1 of every real particle
    Ghosts.deformation                           ... and the ghosts' copies
    DamageStage                                  initiation, growth, visibility, bond set
    BondForces                                   interaction-area forces, hourglass, viscosity
    Contact                                      penalty contact between bodies and fragments
    Integration.deposit_heat, kick, constraints  (second half)

Each is built once from the scene, the state and the backend, keeps the kernel
builds it calls, and names the state fields it reads and writes; the kernels of
a particle loop write row i only, except the pair-once force pass (core.forces).
No stage reads the deck: what it needs of it is in setup.parameters.RunParameters.
"""

from __future__ import annotations

import numpy as np

from ..core.contact import SKIN, contact_pairs
from ..core.damage import first_modes, lattice_area_scale
from ..core.kinematics import deformation_pass
from ..core.rows import bonds_of
from .cuts import Cuts


class Ghosts:
    """The symmetry planes' mirror ghosts take what their real images hold: the one
    place ghost rows are written, as a distributed backend's halo exchange would be."""

    def __init__(self, scene, state, backend):
        self.active = len(scene.ghost_source) > 0
        self.scene, self.state = scene, state
        self._mirror_kinematics, self._mirror_tensor = backend.mirror_kinematics, backend.mirror_tensor

    def kinematics(self):
        """x, v of the ghosts from their images."""
        s = self.scene
        self._mirror_kinematics(self.state.x, self.state.v, s.n, s.ghost_source, s.ghost_R, s.ghost_t)

    def correction(self):
        s, st = self.scene, self.state
        self._mirror_tensor(st.Linv, s.n, s.ghost_source, s.ghost_R)
        st.supported[s.n:] = st.supported[s.ghost_source]

    def deformation(self):
        """What the force pass reads of a ghost neighbour: F, P L^-1, J, sound speed."""
        s, st = self.scene, self.state
        self._mirror_tensor(st.F, s.n, s.ghost_source, s.ghost_R)
        self._mirror_tensor(st.M, s.n, s.ghost_source, s.ghost_R)
        st.J[s.n:] = st.J[s.ghost_source]
        st.sound_speed[s.n:] = st.sound_speed[s.ghost_source]

    def stress(self):
        """sigma, for damage laws that read a ghost neighbour's stress."""
        s = self.scene
        self._mirror_tensor(self.state.sigma, s.n, s.ghost_source, s.ghost_R)


class Correction:
    """L^-1 and support from the intact bonds, weighted by their damage where the body's
    F and L weigh it (writes Linv, supported, bond_area and flags rate_from_velocities
    for the rows it redid)."""

    def __init__(self, scene, state, backend, ghosts: Ghosts, h_factor: float):
        self.scene, self.state, self.ghosts = scene, state, ghosts
        self._correction, self._bond_areas = backend.correction, backend.bond_areas
        self._area_scale = lattice_area_scale(scene.dim, h_factor)

    def run(self, rows: np.ndarray | None = None):
        """For the particles in `rows` (default: all)."""
        s, st = self.scene, self.state
        rows = np.ones(s.n, np.bool_) if rows is None else rows
        self._correction(s.X, s.volume, s.offsets, s.neighbours, st.damage, s.weighs_damage, s.gradient_weight,
                         s.dim, s.n, st.Linv, st.supported, rows)
        st.rate_from_velocities |= rows
        if self.ghosts.active:
            self.ghosts.correction()
        if st.has("bond_area"):
            changed = np.concatenate([rows, rows[s.ghost_source]])
            self._bond_areas(s.X, s.volume, s.offsets, s.neighbours, s.gradient_weight, self._area_scale, st.Linv,
                             changed, st.bond_area)


class DeformationAndStress:
    """F, J, the Cauchy stress, M = P L^-1 and the stored energy of every real particle;
    rate-form materials advance their state over dt (core.kinematics)."""

    # the state the pass writes, in the kernel's order
    WRITES = ("rate_from_velocities", "F", "J", "M", "sigma", "deviator", "material_state", "stored_energy",
              "sound_speed")

    def __init__(self, scene, state, backend):
        self.scene, self.state = scene, state
        # the pass compiled with the stress updates of the scene's material models
        self._kernel = backend.build(deformation_pass(scene.stress_kernels))
        self.rate_form = scene.rate_form[scene.material[: scene.n]]
        self.elastic = ~self.rate_form  # their stored energy is strain energy (solver.energy)
        self.need_rate = bool(self.rate_form.any())
        self._scratch = None  # {name: array} for a pass that must not touch the state (stored_energy_now)

    # the pass's `rows` for every particle
    EVERY_ROW = np.zeros(0, np.int64)

    def run(self, dt: float):
        s, st = self.scene, self.state
        self._kernel(st.x, st.v, s.X, s.volume, s.offsets, s.neighbours, st.damage, s.weighs_damage,
                     s.gradient_weight, s.dim, s.n, dt, st.Linv, st.supported, s.material, s.model, s.stiffness,
                     s.params, s.axes,
                     *(getattr(st, name) for name in self.WRITES), self.need_rate, self.EVERY_ROW)

    def stored_energy_now(self, rows: np.ndarray) -> np.ndarray:
        """The stored energy per reference volume of the real particles `rows` (indices,
        not empty) at the current positions, bond set and L^-1, leaving the state as it
        is: the pass at dt 0, over those rows only, into scratch copies of what it
        writes (no material state advances at dt 0)."""
        s, st = self.scene, self.state
        if self._scratch is None:
            self._scratch = {name: np.empty_like(getattr(st, name)) for name in self.WRITES}
        rows = np.ascontiguousarray(rows, np.int64)
        for name, copy in self._scratch.items():
            copy[rows] = getattr(st, name)[rows]  # a material's update may read what it wrote last, in its row
        self._kernel(st.x, st.v, s.X, s.volume, s.offsets, s.neighbours, st.damage, s.weighs_damage,
                     s.gradient_weight, s.dim, s.n, 0.0, st.Linv, st.supported, s.material, s.model, s.stiffness,
                     s.params, s.axes,
                     *self._scratch.values(), self.need_rate, rows)
        return self._scratch["stored_energy"][rows]


class Contact:
    """Penalty forces between particles of bodies that may touch (adds to force; writes
    contact_energy, touching), or between their surface points where a contact entry
    asks for them (docs/architecture.md §3.9). The pair list is a Verlet list with a
    skin of half the contact distance, searched again once a candidate has moved half
    the skin; the pairs of bonds that fail in between are merged into it."""

    def __init__(self, scene, state, backend):
        self.scene, self.state = scene, state
        self.active = len(scene.contact_candidates) > 0
        self.skin = SKIN * float(np.max(scene.contact_distance)) if self.active else 0.0
        self.pairs: tuple[np.ndarray, np.ndarray] | None = None  # searched again when None
        self.searches = 0
        self.anchor = np.zeros((len(scene.contact_candidates), 3))  # where the candidates were then
        self._scan_pairs, self._largest_move = backend.scan_pairs, backend.largest_move
        self._contact_forces = backend.contact_forces
        self._count_failed, self._merge_failed = backend.count_failed_pairs, backend.merge_failed_pairs
        self.candidate_row = np.full(scene.n_total, -1, np.int64)
        self.candidate_row[scene.contact_candidates] = np.arange(len(scene.contact_candidates))
        # how far apart a pair may be and still enter the list, per pair of bodies, as contact_pairs takes it
        self.reach = np.where(scene.contact_allowed, scene.contact_distance + self.skin, 0.0)
        # bodies touching by their surface points (setup.surface): where those points are, and
        # the force on each, which the layers then take
        self.surface = scene.surface
        if self.surface.active:
            self._surface_positions, self._spread = backend.surface_positions, backend.spread_surface_forces
            self.surface_x = np.zeros((scene.n_total, 3))
            self.surface_force = np.zeros((scene.n, 3))
        else:
            self.surface_x, self.surface_force = None, np.zeros((0, 3))

    def invalidate(self):
        self.pairs = None

    def add_failed_bonds(self, rows: np.ndarray, failed: np.ndarray, rest_length: np.ndarray):
        """Merge the pairs of the bonds marked in `failed` (rows `rows`) into the list:
        their ends may touch now. Within the contact distance plus the skin, as a search
        would take them, and in each row in neighbour order, as a search leaves it, so
        the forces are summed in the same order either way. A pair farther apart cannot
        close the skin before the next search. In the sphere scene bonds fail in most
        steps, and searching the whole list again each time made contact the largest stage."""
        if self.pairs is None or not self.active:
            return
        s, st = self.scene, self.state
        pair_offsets, pairs, pair_distance = self.pairs
        counts = np.zeros(len(s.contact_candidates), np.int64)
        self._count_failed(rows, st.x, s.body, self.candidate_row, s.contact_allowed, self.reach, s.offsets,
                           s.neighbours, failed, pair_offsets, pairs, counts)
        if not counts.any():
            return
        new_offsets = pair_offsets.copy()
        new_offsets[1:] += np.cumsum(counts)
        new_pairs = np.empty(new_offsets[-1], pairs.dtype)
        new_distance = np.empty(new_offsets[-1], pair_distance.dtype)
        self._merge_failed(st.x, s.body, s.contact_candidates, self.candidate_row, s.contact_allowed, self.reach,
                           s.contact_distance, s.offsets, s.neighbours, failed, rest_length, pair_offsets, pairs,
                           pair_distance, counts, new_offsets, new_pairs, new_distance)
        self.pairs = (new_offsets, new_pairs, new_distance)

    def run(self):
        s, st = self.scene, self.state
        candidates = s.contact_candidates
        if self.pairs is None or self._largest_move(st.x, self.anchor, candidates) > 0.5 * self.skin:
            self.pairs = contact_pairs(self._scan_pairs, st.x, s.body, candidates, s.n, s.dim, s.contact_allowed,
                                       s.contact_distance, self.skin, s.offsets, s.neighbours, st.damage,
                                       st.contact_rest)
            self.anchor[:] = st.x[candidates]
            self.searches += 1
        u = self.surface
        if u.active:
            self._surface_positions(st.x, u.particle, u.offsets, u.members, u.weights, u.shift, u.ghosts,
                                    s.ghost_source, s.ghost_R, s.ghost_t, s.n, self.surface_x)
        surface_x = self.surface_x if u.active else st.x
        self._contact_forces(st.x, surface_x, s.contact_layered, s.body, candidates, s.n, s.contact_stiffness,
                             *self.pairs, st.force, self.surface_force, st.contact_energy, st.touching)
        if u.active:
            self._spread(u.particle, u.offsets, u.members, u.weights, s.ghost_source, s.ghost_R, s.n,
                         self.surface_force, st.force)


class BondForces:
    """Internal force of every real particle (writes force, hourglass_force, viscous_heat,
    withheld_force)."""

    def __init__(self, scene, state, backend, params, pair_reverse: np.ndarray):
        self.scene, self.state = scene, state
        self._kernel = backend.bond_forces
        self.hourglass_coefficient = params.hourglass_coefficient
        self.viscosity = (params.viscosity_linear, params.viscosity_quadratic)
        # the force pass reads the other copy of a bond only where it can differ (core.damage.ONE_SIDED)
        self.pair_reverse = pair_reverse
        # where F and L weight a bond by its damage the forces are the stored energy's
        # gradient at fixed damage, so nothing is withheld: what the damage takes is booked
        # by the damage stage when it reweights. A bond joins two particles of one body, so
        # zeroing the body's rows drops exactly its bonds' withheld parts
        if len(state.withheld_force):
            self._weighted_rows = np.flatnonzero(scene.weighs_damage[: scene.n] > 0.0)
        else:
            self._weighted_rows = np.zeros(0, np.int64)

    def run(self):
        s, st = self.scene, self.state
        self._kernel(st.x, st.v, s.X, s.volume, s.density, st.J, st.sound_speed, s.offsets, s.upper, s.neighbours,
                     self.pair_reverse, s.slab_width, st.damage, s.gradient_weight, s.hourglass_weight, s.h, s.dim,
                     s.n, st.M, st.F, st.supported, s.hourglass_modulus, self.hourglass_coefficient, *self.viscosity,
                     st.force, st.hourglass_force, st.viscous_heat, st.withheld_force)
        if len(self._weighted_rows):
            st.withheld_force[self._weighted_rows] = 0.0


class DamageStage:
    """Between the stress update and the forces (docs/architecture.md §4): bonds that fail
    now act in this step's forces; F and L see them from the next step on. Writes
    damage, damaging, row_damaging, bond_state, failed, bond_mode, failure_mode and the
    particle measures; a failure changes the bond set (Correction, Contact)."""

    def __init__(self, scene, state, backend, laws, ghosts: Ghosts, correction: Correction, contact: Contact,
                 deformation: DeformationAndStress):
        self.scene, self.state, self.laws = scene, state, laws
        self.ghosts, self.correction, self.contact, self.deformation = ghosts, correction, contact, deformation
        # the strain energy the failed bonds took with them, since the ledger last took it (take_fracture)
        self.fracture = 0.0
        self.calls = 0
        self.first_failure: float | None = None  # time the first bond reached damage 1
        self.cuts = Cuts(scene, [(int(scene.body[law.first]), law.first, law.last) for law in laws])
        self._now = 0.0  # the time a failure in update_bond_set happens at
        self._damage_bonds = [backend.build(law.driver.damage_bonds) for law in laws]
        self._visibility_bonds = [backend.build(law.driver.visibility_bonds) for law in laws]
        self.any_rule = any(law.rule is not None for law in laws)
        self._row_failed = np.zeros(scene.n, np.bool_)
        self._row_grew = np.zeros(scene.n, np.bool_)
        b = backend
        self._particle_measures, self._tension_bounds = b.particle_measures, b.tension_bounds
        self._symmetrise, self._rows_with, self._detach = b.symmetrise, b.rows_with, b.detach
        self._every_row = np.arange(scene.n)
        self._no_rows = np.zeros(0, np.int64)
        self._copy_upward = b.copy_upward
        self._first_modes = b.build(first_modes)
        self._record_rest_lengths = b.record_rest_lengths
        # the real particles whose F and L weight a bond by its damage (`kinematics: damaged`)
        self._weighted = scene.weighs_damage[: scene.n] > 0.0
        self._any_weighted = bool(self._weighted.any())

    def compile_first_crack(self):
        """Compile what the first crack runs now, on empty ranges, so that neither the
        step's profile nor the progress estimate stalls there."""
        s, st = self.scene, self.state
        no_rows = self._no_rows
        for law, visibility_bonds in zip(self.laws, self._visibility_bonds):
            if law.rule is not None:
                visibility_bonds(no_rows, law.rule_params, s.X, s.offsets, s.neighbours, st.damage, st.failed)
        self._symmetrise(no_rows, s.offsets, s.damage_partner, st.damage, st.failed)
        self._rows_with(no_rows, s.offsets, st.failed, np.zeros(s.n, np.bool_))
        self._detach(no_rows, s.offsets, s.neighbours, np.zeros(s.n, np.bool_), st.damage, st.failed)
        self._first_modes(0, 0, s.offsets, st.bond_mode, st.failure_mode)

    def run(self, dt: float):
        s, st = self.scene, self.state
        self.calls += 1
        if self.ghosts.active:
            self.ghosts.stress()
        if st.has("von_mises"):
            self._particle_measures(st.sigma, s.n_total, st.von_mises, st.max_principal)
        volume_change = s.volume * (st.J - st.J_before)
        tension_max = von_mises_max = 0.0
        if st.has("tension"):
            self._tension_bounds(st.sigma, s.n_total, st.tension)
            tension_max = float(st.tension.max())
            von_mises_max = float(st.von_mises.max(initial=0.0))
        failures = started = 0
        for law, damage_bonds in zip(self.laws, self._damage_bonds):
            failed, begun = damage_bonds(
                law.first, law.last, law.criterion_params, law.needs_initiation, law.growth_params, law.needs_growth,
                law.screened, st.tension, tension_max, von_mises_max, law.pairs_once, s.upper, s.reverse, st.x,
                s.X, s.offsets, s.neighbours, st.sigma, s.axes, st.von_mises, st.max_principal, volume_change,
                st.bond_area, dt, st.damage, st.damaging, st.row_damaging, st.bond_state, st.failed, self._row_failed,
                law.weakness, law.row_weakness, law.mode_codes, st.bond_mode, self._row_grew)
            failures += failed
            started += begun
        if started:  # only then can a particle have its first damaging bond
            for law in self.laws:
                self._first_modes(law.first, law.last, s.offsets, st.bond_mode, st.failure_mode)
        # a bond that grows where F and L weight it by its damage changes them: in every step
        # it grows in (a Cochran-Banner bond only in those that open it)
        regrown = self._any_weighted and bool((self._row_grew & self._weighted).any())
        if not failures and not regrown:
            return
        self._now = st.time + dt  # the stage runs for the end of the step being taken
        if failures and self.first_failure is None:
            self.first_failure = self._now
        # The rows whose damage may differ from their partners': those the drivers saw a
        # bond fail or grow in. Only a growing or a failing bond changes its damage, and
        # every pair was equal after the last failure (or, where F and L weight the bonds,
        # after the last step). Without a failure, only the weighted rows that grew.
        if failures:
            shared = np.flatnonzero(self._row_failed | st.row_damaging)
        else:
            shared = np.flatnonzero(self._row_grew & self._weighted)
        # both ends of a bond must see it fail before the rules run, and see what they broke after
        if failures and self.any_rule:
            self._symmetrise(shared, s.offsets, s.damage_partner, st.damage, st.failed)
            failing = self._rows_failing_after(shared)
            for law, visibility_bonds in zip(self.laws, self._visibility_bonds):
                if law.rule is not None:
                    rows = failing[(failing >= law.first) & (failing < law.last)]
                    visibility_bonds(rows, law.rule_params, s.X, s.offsets, s.neighbours, st.damage, st.failed)
            shared = np.union1d(shared, self._rows_failing_after(shared))  # a rule breaks bonds only there
        self._symmetrise(shared, s.offsets, s.damage_partner, st.damage, st.failed)
        failing = self._rows_failing_after(shared) if failures else self._no_rows
        self.update_bond_set(failing, self._rows_regrown(shared) if regrown else None)

    def _rows_failing_after(self, shared: np.ndarray) -> np.ndarray:
        """The rows with a failed bond once the rows `shared` have handed their bonds'
        flags to the partners (symmetrise): those of `shared` with one, and the rows of
        their failed bonds' partners."""
        s, st = self.scene, self.state
        failing = np.zeros(s.n, np.bool_)
        self._rows_with(shared, s.offsets, st.failed, failing)
        mine = np.flatnonzero(failing)
        bonds = bonds_of(s.offsets, mine)
        return np.union1d(mine, self._partner_rows(bonds[st.failed[bonds]])).astype(np.int64)

    def _rows_regrown(self, shared: np.ndarray) -> np.ndarray:
        """Flags the weighted rows whose bonds' damage grew, once `shared` has handed it
        to the partners: those of `shared` with a bond that grew in this step, and the
        rows of the partners of their bonds still growing."""
        s, st = self.scene, self.state
        mine = shared[self._row_grew[shared] & self._weighted[shared]]
        bonds = bonds_of(s.offsets, mine)
        regrown = np.zeros(s.n, np.bool_)
        regrown[mine] = True
        regrown[self._partner_rows(bonds[st.damaging[bonds] & (st.damage[bonds] < 1.0)])] = True
        return regrown

    def _partner_rows(self, bonds: np.ndarray) -> np.ndarray:
        """The rows of the real partners of `bonds`."""
        s = self.scene
        partners = s.damage_partner[bonds]
        return np.searchsorted(s.offsets, partners[partners >= 0], side="right") - 1

    def _rows_touching(self, lost: np.ndarray) -> np.ndarray:
        """The rows with a bond to a particle in `lost`: the lost particles' own and their
        neighbours'. Every row when a ghost is lost, since a ghost has no list of the
        rows that hold it."""
        s = self.scene
        if lost[s.n:].any():
            return self._every_row
        mine = np.flatnonzero(lost[: s.n])
        near = s.neighbours[bonds_of(s.offsets, mine)]
        return np.union1d(mine, near[near < s.n]).astype(np.int64)

    def update_bond_set(self, rows: np.ndarray | None = None, reweighted: np.ndarray | None = None):
        """L^-1 and support for the particles with bonds marked in `failed`, which lie in
        `rows` (None: in any row), and for those flagged in `reweighted` (rows whose F and
        L weight their bonds by a damage that grew; None: none). A particle
        that loses its support is debris: it leaves every bond it still has, and
        meets its old neighbours through contact; that can take others' support in
        turn, so this repeats until no particle loses it. Left bonded, debris hung on
        neighbours whose L^-1 is large, at frequencies the time step does not resolve,
        and the rubble of the 3D flyer-plate column gained energy until the run blew up
        (docs/decisions.md)."""
        s, st = self.scene, self.state
        changed = np.zeros(s.n, np.bool_)  # every row whose bond set changed in this stage
        changed_now = np.zeros(s.n, np.bool_)  # those of one pass of the cascade
        touching = self._every_row if rows is None else rows  # the rows a pass's failures can lie in
        while True:
            changed_now[:] = False
            self._rows_with(touching, s.offsets, st.failed, changed_now)
            if reweighted is not None:  # the first pass only: the cascade's passes follow failures
                changed_now |= reweighted
                reweighted = None
            changed |= changed_now
            rows = np.flatnonzero(changed_now)
            self._record_rest_lengths(rows, s.offsets, s.neighbours, st.x, st.failed, st.contact_rest)
            self.contact.add_failed_bonds(rows, st.failed, st.contact_rest)  # their ends may touch now
            failed_bonds = bonds_of(s.offsets, rows)
            failed_bonds = failed_bonds[st.failed[failed_bonds]]
            if len(failed_bonds) and self.first_failure is None:  # a particle detached in a step no bond failed in
                self.first_failure = self._now
            self.cuts.record(failed_bonds, self._now)
            st.failed[failed_bonds] = False
            supported_before = st.supported.copy()
            self.correction.run(changed_now)
            lost = supported_before & ~st.supported
            if not lost.any():
                break
            touching = self._rows_touching(lost)  # the next pass's failures are the detached bonds
            if not self._detach(touching, s.offsets, s.neighbours, lost, st.damage, st.failed):
                break
        self._book_fracture(changed)

    def _book_fracture(self, changed: np.ndarray):
        """The strain energy of elastic particles whose bond set changed, less what they
        store with their new bonds at the same positions: F jumps when a failed bond
        leaves it, and a particle without support stores nothing (docs/decisions.md,
        Damage: *Fracture energy*). Their stored energy becomes the new one. Rate-form
        materials keep their internal energy."""
        rows = np.flatnonzero(changed & self.deformation.elastic)
        if not rows.size:
            return
        before = self.state.stored_energy[rows]
        after = self.deformation.stored_energy_now(rows)
        self.fracture += float(self.scene.volume[rows] @ (before - after))
        # the ledger's strain term, the only reader of the stored energy, then counts the
        # energy this step ends with once, not both as stored and as fracture
        self.state.stored_energy[rows] = after

    def take_fracture(self) -> float:
        booked, self.fracture = self.fracture, 0.0
        return booked

    def prepare_checkpoint(self):
        """The drivers keep the state of laws that grow each pair once in the pair's lower
        copy; a checkpoint holds both copies."""
        s, st = self.scene, self.state
        for law in self.laws:
            if law.pairs_once:
                self._copy_upward(law.first, law.last, s.offsets, s.upper, s.reverse, st.bond_state)

    def restore(self):
        """The rows with a bond still growing, from the restored bonds."""
        s, st = self.scene, self.state
        self._rows_with(self._every_row, s.offsets, st.damaging & (st.damage < 1.0), st.row_damaging)


class Integration:
    """Velocity Verlet's particle updates and the velocity constraints (writes v, x,
    material_state's internal energy)."""

    def __init__(self, scene, state, backend, rate_form: np.ndarray):
        self.scene, self.state, self.rate_form = scene, state, rate_form
        self._kick, self._drift, self._power = backend.kick, backend.drift, backend.power
        self._deposit_heat, self._impose_velocity = backend.deposit_heat, backend.impose_velocity
        self.constrained = len(scene.constraint_index) > 0

    def kick(self, half_dt: float):
        s = self.scene
        self._kick(self.state.v, self.state.force, s.mass, half_dt, s.n)

    def drift(self, dt: float):
        self._drift(self.state.x, self.state.v, dt, self.scene.n)

    def constraints(self) -> float:
        """Imposes the constrained velocities; returns the work they did."""
        if not self.constrained:
            return 0.0
        s = self.scene
        return self._impose_velocity(self.state.v, s.mass, s.constraint_index, s.constraint_mask, s.constraint_value)

    def deposit_heat(self, dt: float) -> float:
        """Viscous heat: internal energy of rate-form materials; returns what elastic ones lose."""
        s, st = self.scene, self.state
        return self._deposit_heat(st.viscous_heat, dt, self.rate_form, s.volume, st.material_state, s.n)

    def power(self, f: np.ndarray) -> float:
        return self._power(f, self.state.v, self.scene.n)
