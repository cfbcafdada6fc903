"""Deck in, state and output out: the one place the step loop lives.

The step is velocity Verlet (kick, drift, forces, kick) with the time step of
DESIGN §3; each stage is one jitted kernel over the struct-of-arrays state, so
the Python loop makes a handful of calls per step and never touches a bond.
"""

from __future__ import annotations

import json
import sys
import time as wallclock
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ._jit import SERIAL_BELOW_BONDS, use_serial_builds
from .core.boundaries import impose_velocity, mirror_kinematics, mirror_tensor
from .core.contact import SKIN, contact_forces, contact_pairs, largest_move
from .core.damage import (bond_areas, copy_upward, detach, lattice_area_scale, particle_measures, rows_with,
                          symmetrise, tension_bounds)
from .core.forces import bond_forces, hourglass_stiffness
from .core.integration import deposit_heat, drift, kick, power, wave_dt
from .core.kinematics import MODEL_PLASTIC_HYDRO, correction, deformation_and_stress
from .deck.models import Deck
from .setup.laws import compile_damage
from .setup.scene import SPRING_SAFETY, Scene, build_scene, contact_springs

VOIGT = ((0, 0), (1, 1), (2, 2), (1, 2), (0, 2), (0, 1))
_STRESS = {"stress_xx": (0, 0), "stress_yy": (1, 1), "stress_zz": (2, 2), "stress_yz": (1, 2), "stress_xz": (0, 2), "stress_xy": (0, 1)}
_AXIS = {"x": 0, "y": 1, "z": 2}


class RunError(RuntimeError):
    """A run that failed: which step, which particle, which quantity."""


@dataclass
class Energy:
    kinetic: float = 0.0
    strain: float = 0.0  # elastic strain energy
    internal: float = 0.0  # internal energy of rate-form (plastic, EOS) materials
    contact: float = 0.0
    hourglass: float = 0.0  # work absorbed by the hourglass springs
    viscous: float = 0.0  # artificial-viscosity heat of elastic materials (rate-form ones keep it as internal energy)
    # work the damaged part of the bond forces did not do: F and the stored energy count a
    # damaging bond whole, its force only by (1 - w)
    damage: float = 0.0
    boundary_work: float = 0.0  # work done on the body by imposed velocities

    @property
    def total(self) -> float:
        return self.kinetic + self.strain + self.internal + self.contact + self.hourglass + self.viscous + self.damage


@dataclass
class Result:
    summary: dict
    gauges: dict[str, dict[str, np.ndarray]]
    energy: dict[str, np.ndarray]
    output: Path | None = None
    state: "Simulation | None" = field(default=None, repr=False)


class Simulation:
    def __init__(self, deck: Deck, scene: Scene | None = None, profile: bool = False,
                 serial_builds: bool | None = None):
        """`serial_builds` None: the serial builds of the kernels for a scene under
        SERIAL_BELOW_BONDS, the threaded ones above (sphdmg._jit.ThreadedKernel)."""
        self.deck = deck
        self.profile: dict[str, float] | None = {} if profile else None
        self._last_tick = wallclock.perf_counter()
        self.scene = s = scene or build_scene(deck)
        # before the first forces compile the kernels
        self.serial_builds = s.n_bonds < SERIAL_BELOW_BONDS if serial_builds is None else serial_builds
        use_serial_builds(self.serial_builds)
        nt, n = s.n_total, s.n
        self.x = s.X.copy()
        self.v = np.zeros((nt, 3))
        self.v[:n] = s.velocity
        self.damage = np.zeros(s.n_bonds)
        self.Linv = np.zeros((nt, 3, 3))
        self.supported = np.zeros(nt, np.bool_)
        self.F = np.zeros((nt, 3, 3))
        self.F[:] = np.eye(3)
        self.J = np.ones(nt)
        self.M = np.zeros((nt, 3, 3))
        self.sigma = np.zeros((nt, 3, 3))  # ghosts' rows mirrored only when damage laws read them
        self.stored_energy = np.zeros(n)
        self.deviator = np.zeros((n, 3, 3))
        # per particle: plastic strain, internal energy per reference volume, pressure, J, sound speed
        self.material_state = np.zeros((n, 5))
        self.material_state[:, 3] = 1.0
        self.material_state[:, 4] = s.wave_speed[:n]
        self.sound_speed = s.wave_speed.copy()
        self._rate_form = s.model[s.material[:n]] == MODEL_PLASTIC_HYDRO
        self._need_rate = bool(self._rate_form.any())
        # rows whose last F rests on other bonds or another L^-1 than the next will
        # (core.kinematics: the others take their rate from the change of F)
        self.rate_from_velocities = np.ones(n, np.bool_)
        self.force = np.zeros((n, 3))
        self.hourglass_force = np.zeros((n, 3))
        self.viscous_heat = np.zeros(n)
        visc = deck.viscosity
        self._viscosity = (visc.linear, visc.quadratic) if visc is not None else (0.0, 0.0)
        self.contact_energy = np.zeros(nt)
        self.time = 0.0
        self.step_count = 0
        self.energy = Energy()
        self._hourglass_power = 0.0
        self._has_contact = len(s.contact_candidates) > 0
        self._contact_skin = SKIN * float(np.max(s.contact_distance)) if self._has_contact else 0.0
        self._contact_pairs: tuple[np.ndarray, np.ndarray] | None = None  # searched again when None
        self._contact_anchor = np.zeros((len(s.contact_candidates), 3))  # where the candidates were then
        self._hourglass_limit = self._hourglass_dt()
        self.touching = np.zeros(nt, np.int64)  # contacts each particle pressed in the last force pass
        self.damage_laws = compile_damage(deck, s)
        if self.damage_laws:
            size = max(1, max(law.state_size for law in self.damage_laws))
            self.bond_state = np.zeros((s.n_bonds, size))
            self.damaging = np.zeros(s.n_bonds, np.bool_)
            self.row_damaging = np.zeros(n, np.bool_)  # rows with a damaging bond, which no screen skips
            self.failed = np.zeros(s.n_bonds, np.bool_)
            measures = any(law.needs("von_mises") or law.needs("max_principal") for law in self.damage_laws)
            self.von_mises = np.zeros(nt if measures else 0)
            self.max_principal = np.zeros(nt if measures else 0)
            self._J_before = np.ones(nt)
            self.tension = np.zeros(nt if any(law.screened for law in self.damage_laws) else 0)
        self.withheld_force = np.zeros((n if self.damage_laws else 0, 3))
        # the force pass reads the other copy of a bond only where it can differ
        one_sided = not all(law.pairs_once for law in self.damage_laws)
        self._pair_reverse = s.reverse if one_sided else np.zeros(0, s.reverse.dtype)
        # bond areas are kept only for laws that read them, and follow L^-1; float32 is
        # ample for an area and halves the array (memory per particle, DESIGN §7)
        self.bond_area = np.zeros(s.n_bonds if any(law.needs("area") for law in self.damage_laws) else 0, np.float32)
        self._area_scale = lattice_area_scale(s.dim, deck.kernel.h_factor)
        self.stage_calls = {"damage": 0}
        self.first_failure: float | None = None  # time the first bond reached damage 1
        self.update_correction()
        if self.damage_laws:
            # compile what the first crack runs now, on empty ranges, so that neither the
            # step's profile nor the progress estimate stalls there
            for law in self.damage_laws:
                if law.rule is not None:
                    law.driver.visibility_bonds(law.first, law.first, law.rule_params, s.X, s.offsets, s.neighbours,
                                                self.damage, self.failed)
            symmetrise(0, s.offsets, s.reverse, self.damage, self.failed)
            rows_with(0, s.offsets, self.failed, np.zeros(s.n, np.bool_))
            detach(0, s.offsets, s.neighbours, np.zeros(s.n, np.bool_), self.damage, self.failed)
        self.apply_constraints()
        self.compute_forces()
        if self.profile is not None:
            self.profile.clear()  # setup and compilation are not the step's
        self._hourglass_power = self._power(self.hourglass_force)
        self._damage_power = self._power(self.withheld_force) if self.damage_laws else 0.0
        self.measure_energy()

    # ------------------------------------------------------------------ stages

    def update_correction(self, rows: np.ndarray | None = None):
        """L^-1 from the intact bonds, for the particles in `rows` (default: all)."""
        s = self.scene
        rows = np.ones(s.n, np.bool_) if rows is None else rows
        correction(s.X, s.volume, s.offsets, s.neighbours, self.damage, s.gradient_weight, s.dim, s.n, self.Linv,
                   self.supported, rows)
        self.rate_from_velocities |= rows
        if len(s.ghost_source):
            mirror_tensor(self.Linv, s.n, s.ghost_source, s.ghost_R)
            self.supported[s.n:] = self.supported[s.ghost_source]
        if len(self.bond_area):
            changed = np.concatenate([rows, rows[s.ghost_source]])
            bond_areas(s.X, s.volume, s.offsets, s.neighbours, s.gradient_weight, self._area_scale, self.Linv, changed,
                       self.bond_area)

    def compute_forces(self, dt: float = 0.0):
        """Forces at the current positions; rate-form materials advance their
        stress over `dt` with the current (mid-step) velocities."""
        s = self.scene
        clock = self._clock
        if len(s.ghost_source):
            mirror_kinematics(self.x, self.v, s.n, s.ghost_source, s.ghost_R, s.ghost_t)
        if self.damage_laws:
            self._J_before[:] = self.J
        clock("symmetry ghosts")
        deformation_and_stress(self.x, self.v, s.X, s.volume, s.offsets, s.neighbours, self.damage, s.gradient_weight,
                               s.dim, s.n, dt, self.Linv, self.supported, s.material, s.model, s.stiffness, s.params,
                               s.axes, self.rate_from_velocities, self.F, self.J, self.M, self.sigma, self.deviator,
                               self.material_state, self.stored_energy, self.sound_speed, self._need_rate)
        clock("deformation and stress")
        if len(s.ghost_source):
            mirror_tensor(self.F, s.n, s.ghost_source, s.ghost_R)
            mirror_tensor(self.M, s.n, s.ghost_source, s.ghost_R)
            self.J[s.n:] = self.J[s.ghost_source]
            self.sound_speed[s.n:] = self.sound_speed[s.ghost_source]
            clock("symmetry ghosts")
        if self.damage_laws and dt > 0.0:
            # not at setup or restore (dt 0): the volume change since the J before
            # would be taken from the fresh J = 1 there, and grow every damaging bond
            self.damage_stage(dt)
            clock("damage")
        bond_forces(self.x, self.v, s.X, s.volume, s.density, self.J, self.sound_speed, s.offsets, s.upper,
                    s.neighbours, self._pair_reverse, s.slab_width, self.damage, s.gradient_weight,
                    s.hourglass_weight, s.h, s.dim, s.n, self.M, self.F, self.supported, s.hourglass_modulus,
                    self.deck.hourglass.coefficient, *self._viscosity, self.force, self.hourglass_force,
                    self.viscous_heat, self.withheld_force)
        clock("bond forces")
        if self._has_contact:
            candidates = s.contact_candidates
            if (self._contact_pairs is None
                    or largest_move(self.x, self._contact_anchor, candidates) > 0.5 * self._contact_skin):
                self._contact_pairs = contact_pairs(self.x, s.body, candidates, s.n, s.dim, s.contact_allowed,
                                                    s.contact_distance, self._contact_skin, s.offsets, s.neighbours,
                                                    self.damage)
                self._contact_anchor[:] = self.x[candidates]
            contact_forces(self.x, s.body, candidates, s.n, s.contact_distance, s.contact_stiffness,
                           *self._contact_pairs, self.force, self.contact_energy, self.touching)
            clock("contact")

    def _clock(self, stage: str):
        """With profiling on, charge the time since the last call to `stage`."""
        if self.profile is None:
            return
        now = wallclock.perf_counter()
        self.profile[stage] = self.profile.get(stage, 0.0) + now - self._last_tick
        self._last_tick = now

    def damage_stage(self, dt: float):
        """DESIGN §4, between the stress update and the forces. Bonds that fail now
        act in this step's forces; F and L see them from the next step on."""
        s = self.scene
        self.stage_calls["damage"] += 1
        if len(s.ghost_source):
            mirror_tensor(self.sigma, s.n, s.ghost_source, s.ghost_R)
        if len(self.von_mises):  # sized at setup for laws that read the particle measures
            particle_measures(self.sigma, s.n_total, self.von_mises, self.max_principal)
        volume_change = s.volume * (self.J - self._J_before)
        tension_max = von_mises_max = 0.0
        if len(self.tension):
            tension_bounds(self.sigma, s.n_total, self.tension)
            tension_max = float(self.tension.max())
            von_mises_max = float(self.von_mises.max(initial=0.0))
        failures = 0
        for law in self.damage_laws:
            failures += law.driver.damage_bonds(
                law.first, law.last, law.criterion_params, law.needs_initiation, law.growth_params, law.needs_growth,
                law.screened, self.tension, tension_max, von_mises_max, law.pairs_once, s.upper, s.reverse, self.x,
                s.X, s.offsets, s.neighbours,
                self.sigma, s.axes, self.von_mises, self.max_principal, volume_change, self.bond_area, dt, self.damage,
                self.damaging, self.row_damaging, self.bond_state, self.failed)
        if not failures:
            return
        if self.first_failure is None:
            self.first_failure = self.time + dt  # the stage runs for the end of the step being taken
        # both ends of a bond must see it fail before the rules run, and see what they broke after
        symmetrise(s.n, s.offsets, s.reverse, self.damage, self.failed)
        for law in self.damage_laws:
            if law.rule is not None:
                law.driver.visibility_bonds(law.first, law.last, law.rule_params, s.X, s.offsets, s.neighbours,
                                            self.damage, self.failed)
        symmetrise(s.n, s.offsets, s.reverse, self.damage, self.failed)
        self.update_bond_set()

    def update_bond_set(self):
        """L^-1 and support for the particles with bonds marked in `failed`. A particle
        that loses its support is debris: it leaves every bond it still has, and
        meets its old neighbours through contact; that can take others' support in
        turn, so this repeats until no particle loses it. Left bonded, debris hung on
        neighbours whose L^-1 is large, at frequencies the time step does not resolve,
        and the rubble of the 3D flyer-plate column gained energy until the run blew up
        (docs/decisions.md)."""
        s = self.scene
        changed = np.zeros(s.n, np.bool_)
        self._contact_pairs = None  # the particles of a failed bond may touch now
        while True:
            rows_with(s.n, s.offsets, self.failed, changed)
            self.failed[:] = False
            supported_before = self.supported.copy()
            self.update_correction(changed)
            lost = supported_before & ~self.supported
            if not lost.any() or not detach(s.n, s.offsets, s.neighbours, lost, self.damage, self.failed):
                return

    def apply_constraints(self):
        s = self.scene
        if len(s.constraint_index):
            self.energy.boundary_work += impose_velocity(self.v, s.mass, s.constraint_index, s.constraint_mask,
                                                         s.constraint_value)

    def _hourglass_dt(self) -> float:
        s = self.scene
        coefficient = self.deck.hourglass.coefficient
        if coefficient == 0.0:
            return np.inf
        k = np.zeros(s.n)
        hourglass_stiffness(s.volume, s.offsets, s.neighbours, s.hourglass_weight, s.n, s.hourglass_modulus,
                            coefficient, k)
        # Gershgorin bound of the springs' highest frequency, for each particle
        omega = np.sqrt(2.0 * np.max(k / s.mass))
        return SPRING_SAFETY * 2.0 / omega

    def spring_dt(self) -> float:
        """Half the stability limit of the stiffest spring: hourglass, or contact with as
        many contacts as the most crowded particle had in the last force pass (fragments
        of a broken body can press one particle from all sides)."""
        if not self._has_contact:
            return self._hourglass_limit
        crowd = max(int(self.touching.max(initial=0)), contact_springs(self.scene.dim))
        return min(self.scene.contact_dt * np.sqrt(contact_springs(self.scene.dim) / crowd), self._hourglass_limit)

    def stable_dt(self) -> float:
        """CFL on the wave speed, and a fixed fraction of the stability limit of the
        stiffest penalty spring (contact, hourglass), whichever is smaller."""
        s = self.scene
        dt = min(self.deck.time.cfl * wave_dt(s.h, self.sound_speed, self.v, s.n), self.spring_dt())
        if self.deck.time.dt is not None:
            dt = min(dt, self.deck.time.dt)
        return float(dt)

    def step(self, dt: float):
        s, n = self.scene, self.scene.n
        self._clock("other")
        kick(self.v, self.force, s.mass, 0.5 * dt, n)
        self.apply_constraints()
        drift(self.x, self.v, dt, n)
        self._clock("integration and boundaries")
        self.compute_forces(dt)
        # viscous heat: internal energy of rate-form materials, a loss for elastic ones
        self.energy.viscous += deposit_heat(self.viscous_heat, dt, self._rate_form, s.volume, self.material_state, n)
        kick(self.v, self.force, s.mass, 0.5 * dt, n)
        self.apply_constraints()
        # the work of the non-conservative forces, trapezoidal in time
        hourglass_power = self._power(self.hourglass_force)
        self.energy.hourglass -= 0.5 * dt * (self._hourglass_power + hourglass_power)
        self._hourglass_power = hourglass_power
        if self.damage_laws:
            damage_power = self._power(self.withheld_force)
            self.energy.damage += 0.5 * dt * (self._damage_power + damage_power)
            self._damage_power = damage_power
        self.time += dt
        self._clock("integration and boundaries")
        self.step_count += 1

    def _power(self, f) -> float:
        return power(f, self.v, self.scene.n)

    def measure_energy(self) -> Energy:
        s = self.scene
        e = self.energy
        e.kinetic = 0.5 * float(np.einsum("i,ij,ij->", s.mass, self.v[: s.n], self.v[: s.n]))
        elastic = ~self._rate_form
        e.strain = float(s.volume[: s.n][elastic] @ self.stored_energy[elastic])
        e.internal = float(s.volume[: s.n][self._rate_form] @ self.material_state[self._rate_form, 1])
        e.contact = float(np.sum(self.contact_energy[: s.n]))
        return e

    def check_finite(self):
        n = self.scene.n
        for name, arr in (("velocity", self.v[:n]), ("position", self.x[:n]), ("stress", self.sigma[:n])):
            bad = ~np.isfinite(arr.reshape(n, -1)).all(axis=1)
            if bad.any():
                i = int(np.argmax(bad))
                raise RunError(f"step {self.step_count} (t = {self.time:.6g} s): {name} of particle {i} "
                               f"(body '{self.scene.body_names[self.scene.body[i]]}') is not finite")

    def checkpoint(self) -> tuple[dict, dict]:
        """What a restart needs: the state of every particle and bond, and the
        energy accumulated by the non-conservative terms."""
        n = self.scene.n
        # the force too: it was taken with the mid-step velocity, which viscosity reads
        arrays = {"position": self.x[:n], "velocity": self.v[:n], "force": self.force, "damage": self.damage,
                  "deviator": self.deviator, "material_state": self.material_state}
        if self.damage_laws:
            s = self.scene
            for law in self.damage_laws:
                if law.pairs_once:  # the driver keeps these laws' state in a pair's lower copy
                    copy_upward(law.first, law.last, s.offsets, s.upper, s.reverse, self.bond_state)
            arrays.update(damaging=self.damaging, bond_state=self.bond_state)
        e = self.energy
        attrs = {"time": self.time, "step": self.step_count, "hourglass": e.hourglass, "viscous": e.viscous,
                 "damage": e.damage,
                 "boundary_work": e.boundary_work}
        return arrays, attrs

    def restore(self, arrays: dict, attrs: dict):
        n = self.scene.n
        if arrays["position"].shape != (n, 3) or arrays["damage"].shape != self.damage.shape:
            raise ValueError(f"the checkpoint holds {len(arrays['position'])} particles and {len(arrays['damage'])} "
                             f"bonds, the deck builds {n} and {len(self.damage)}")
        self.x[:n] = arrays["position"]
        self.v[:n] = arrays["velocity"]
        self.damage[:] = arrays["damage"]
        self.deviator[:] = arrays["deviator"]
        if self.damage_laws:
            self.damaging[:] = arrays["damaging"]
            rows_with(self.scene.n, self.scene.offsets, self.damaging, self.row_damaging)
            self.bond_state[:] = arrays["bond_state"]
        self.material_state[:] = arrays["material_state"]
        # a particle without support keeps the sound speed of its last update
        self.sound_speed[:n][self._rate_form] = self.material_state[self._rate_form, 4]
        self._contact_pairs = None
        self.time, self.step_count = float(attrs["time"]), int(attrs["step"])
        for key in ("hourglass", "viscous", "boundary_work"):
            setattr(self.energy, key, float(attrs[key]))
        self.energy.damage = float(attrs.get("damage", 0.0))  # not in checkpoints written before it was booked
        self.update_correction()
        self.compute_forces()
        if "force" in arrays:  # not in checkpoints written before it was kept
            self.force[:] = arrays["force"]
        self._hourglass_power = self._power(self.hourglass_force)
        self._damage_power = self._power(self.withheld_force) if self.damage_laws else 0.0
        self.measure_energy()

    # ------------------------------------------------------------------ what output sees

    def stress_voigt(self) -> np.ndarray:
        return np.stack([self.sigma[: self.scene.n, a, b] for a, b in VOIGT], axis=1)

    def broken_bonds(self) -> np.ndarray:
        """Broken bonds per particle."""
        s = self.scene
        if not s.n_bonds:
            return np.zeros(s.n, np.int32)
        return np.add.reduceat((self.damage >= 1.0).astype(np.int32), s.offsets[:-1]) * (np.diff(s.offsets) > 0)

    def broken_pairs(self) -> np.ndarray:
        """(m, 2) particle pairs i < j of the broken bonds between real particles."""
        s = self.scene
        rows = np.repeat(np.arange(s.n), np.diff(s.offsets))
        pick = (self.damage >= 1.0) & (s.neighbours > rows) & (s.neighbours < s.n)
        return np.stack([rows[pick], s.neighbours[pick]], axis=1)

    def mean_damage(self) -> np.ndarray:
        s = self.scene
        counts = np.diff(s.offsets)
        sums = np.add.reduceat(self.damage, s.offsets[:-1]) if s.n_bonds else np.zeros(s.n)
        return np.where(counts > 0, sums / np.maximum(counts, 1), 0.0)

    def gauge_value(self, particle: int, quantity: str) -> float:
        if quantity in _STRESS:
            a, b = _STRESS[quantity]
            return float(self.sigma[particle, a, b])
        kind, axis = quantity.split("_")
        a = _AXIS[axis]
        if kind == "velocity":
            return float(self.v[particle, a])
        return float(self.x[particle, a] - self.scene.X[particle, a])


class RestartError(ValueError):
    """A checkpoint that does not fit the deck (exit 2: invalid input)."""


def _resume(sim: Simulation, source: Path, path: Path, gauge_hist: dict, energy_hist: dict) -> float:
    """Continue from the checkpoint in `source`; histories up to it are carried on.
    Returns the initial total energy of the original run."""
    import h5py

    from .io.hdf5 import read_checkpoint

    try:
        arrays, attrs = read_checkpoint(source)
        sim.restore(arrays, attrs)
    except (OSError, ValueError, KeyError) as exc:
        raise RestartError(f"--restart {source}: {exc}") from None
    with h5py.File(source, "r") as f:
        for name, hist in gauge_hist.items():
            if f"gauges/{name}" in f:
                keep = f[f"gauges/{name}/time"][()] <= sim.time
                for q in hist:
                    if q in f[f"gauges/{name}"]:
                        hist[q].extend(f[f"gauges/{name}/{q}"][()][keep].tolist())
        keep = f["energy/time"][()] <= sim.time
        for k in energy_hist:
            energy_hist[k].extend(f[f"energy/{k}"][()][keep].tolist())
        e0 = float(f["summary"].attrs.get("energy_initial", energy_hist["total"][0]))
    if source.resolve() != path.resolve():
        import shutil

        shutil.copyfile(source, path)
    return e0


def run(deck: Deck, output: str | Path | None = None, progress: bool = True, stream=sys.stderr,
        write: bool = True, restart: str | Path | None = None, profile: bool = False,
        threads: int | None = None) -> Result:
    """Run a deck to its end time; writes HDF5 + XDMF unless `write` is False.

    With `restart`, the run goes on from the checkpoint of that result file (the
    last snapshot it wrote) and appends to it, or to a copy at `output`. `threads`
    None means numba's setting. A scene below SERIAL_BELOW_BONDS runs the serial
    builds on one thread whatever `threads` says: it is faster so, and the builds
    agree to round-off only (sphdmg._jit, `superword`), so the numbers of a scene
    depend on the deck alone, never on the thread count."""
    import numba

    from .io.hdf5 import OutputWriter
    from .io.progress import Progress

    started = wallclock.perf_counter()
    s = build_scene(deck)
    threads_before = numba.get_num_threads()
    if s.n_bonds < SERIAL_BELOW_BONDS:
        numba.set_num_threads(1)
    elif threads is not None:
        numba.set_num_threads(max(1, min(threads, numba.config.NUMBA_NUM_THREADS)))
    threads_used = numba.get_num_threads()
    try:
        sim = Simulation(deck, s, profile=profile)
    except BaseException:
        numba.set_num_threads(threads_before)
        raise
    end = deck.time.end
    every = deck.output.every or end / 20.0
    path = Path(output or deck.output.file)

    gauge_hist = {g.name: {q: [] for q in ["time"] + g.record} for g in s.gauges}
    energy_keys = ("time", "kinetic", "strain", "internal", "contact", "hourglass", "viscous", "damage", "boundary_work",
                   "total")
    energy_hist = {k: [] for k in energy_keys}
    e0 = _resume(sim, Path(restart), path, gauge_hist, energy_hist) if restart else None

    def record_gauges():
        for g in s.gauges:
            h = gauge_hist[g.name]
            h["time"].append(sim.time)
            for q in g.record:
                h[q].append(sim.gauge_value(g.particle, q))

    def record_energy():
        e = sim.measure_energy()
        for k in energy_keys:
            energy_hist[k].append(sim.time if k == "time" else getattr(e, k))

    writer = None
    if write:
        writer = OutputWriter(path, deck.model_dump_json(by_alias=True), s.body_names, deck.dimension,
                              resume_after=sim.time if restart else None)

    def snapshot():
        if writer is None:
            return
        x = sim.x[: s.n]
        writer.write_snapshot(sim.step_count, sim.time, x, sim.v[: s.n], sim.stress_voigt(), sim.mean_damage(),
                              s.body[: s.n], extra={"displacement": x - s.X[: s.n], "broken_bonds": sim.broken_bonds()})
        if sim.damage_laws:
            writer.write_broken_bonds(sim.broken_pairs(), sim.time)
        writer.write_checkpoint(*sim.checkpoint())
        writer.write_gauges({k: {q: np.asarray(v) for q, v in h.items()} for k, h in gauge_hist.items()})
        writer.write_energy({k: np.asarray(v) for k, v in energy_hist.items()})

    if restart:
        next_snapshot = (np.floor(sim.time / every * (1 + 1e-9)) + 1) * every
    else:
        record_gauges()
        record_energy()
        e0 = sim.energy.total
        snapshot()
        next_snapshot = every
    bar = Progress(end, stream=stream, min_seconds=2.0 if progress else float("inf"))
    status = "completed"
    try:
        while sim.time < end * (1 - 1e-12):
            dt = min(sim.stable_dt(), end - sim.time)
            sim.step(dt)
            record_gauges()
            if sim.step_count % 10 == 0 or sim.time >= end * (1 - 1e-12):
                record_energy()
                sim.check_finite()
            sim._clock("other")
            if sim.time >= next_snapshot * (1 - 1e-9):
                snapshot()
                next_snapshot += every
                sim._clock("output")
            bar.update(sim.time, sim.step_count)
    except KeyboardInterrupt:
        status = "interrupted"
    except RunError:
        status = "failed"
        raise
    finally:
        numba.set_num_threads(threads_before)
        bar.close()
        if status != "completed":
            record_energy()
            snapshot()  # keep the state the run reached
        e = sim.energy
        wall = wallclock.perf_counter() - started
        scale = max(abs(e0), e.kinetic + e.strain, 1e-300)
        summary = {
            "status": status,
            "steps": sim.step_count,
            "simulated_time": sim.time,
            "wall_time": wall,
            "particles": s.n,
            "bonds": s.n_bonds,
            "energy_initial": e0,
            "energy_final": e.total,
            "boundary_work": e.boundary_work,
            "energy_drift": (e.total - e.boundary_work - e0) / scale,
            "threads": threads_used,
            "kernel_builds": "serial" if sim.serial_builds else "threaded",
        }
        if sim.profile is not None:
            summary["profile"] = json.dumps(sim.profile)
        if sim.damage_laws:
            summary["broken_bonds"] = int(len(sim.broken_pairs()))
            summary["first_bond_failure"] = sim.first_failure if sim.first_failure is not None else -1.0
        if writer is not None:
            writer.write_summary(summary)
            writer.close()
    gauges = {k: {q: np.asarray(v) for q, v in h.items()} for k, h in gauge_hist.items()}
    energy = {k: np.asarray(v) for k, v in energy_hist.items()}
    return Result(summary=summary, gauges=gauges, energy=energy, output=path if write else None, state=sim)


def format_summary(summary: dict) -> str:
    return (f"{summary['status']}: {summary['steps']} steps, {summary['simulated_time'] * 1e6:.4g} us simulated "
            f"in {summary['wall_time']:.2f} s wall; {summary['particles']} particles, {summary['bonds']} bonds; "
            f"energy {summary['energy_initial']:.6g} -> {summary['energy_final']:.6g} J"
            + (f" (boundary work {summary['boundary_work']:.4g} J)" if summary["boundary_work"] else "")
            + f", drift {100 * summary['energy_drift']:+.3f} %")


def format_profile(profile: dict[str, float], summary: dict | None = None) -> str:
    total = sum(profile.values()) or 1.0
    rows = [f"  {stage:<28} {seconds:8.3f} s  {100 * seconds / total:5.1f} %"
            for stage, seconds in sorted(profile.items(), key=lambda kv: -kv[1])]
    ran = ""
    if summary is not None and "kernel_builds" in summary:
        threads = summary["threads"]
        ran = f"; {summary['kernel_builds']} kernel builds on {threads} thread{'s' if threads > 1 else ''}"
    return "\n".join([f"stages of the step loop (compilation excluded{ran}):"] + rows)

