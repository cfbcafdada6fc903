"""One simulation: the scene, its state, the backend and the stages, and the step
that runs them (docs/architecture.md §2.6)."""

from __future__ import annotations

import json
import time as wallclock

import numpy as np

from ..deck.models import Deck
from ..setup.laws import compile_damage
from ..setup.parameters import RunParameters
from ..setup.scene import Scene, build_scene
from ..state import State
from .backend import Backend, backend_for
from .energy import EnergyLedger, PowerBook
from .fields import FIELDS, sizes_for
from .stages import BondForces, Contact, Correction, DamageStage, DeformationAndStress, Ghosts, Integration
from .timestep import TimeStepPolicy


# persistent fields that the pass at dt 0 of a restore writes too: the checkpoint's values win
KEPT_OVER_RESTORE = ("force", "rate_from_velocities", "J", "sound_speed", "stored_energy")


class RunError(RuntimeError):
    """A run that failed: which step, which particle, which quantity."""


class StageClock:
    """With profiling on, the wall time of the step loop charged to its stages."""

    def __init__(self, on: bool):
        self.profile: dict[str, float] | None = {} if on else None
        self.last_tick = wallclock.perf_counter()

    def __call__(self, stage: str):
        """Charges the time since the last call to `stage`."""
        if self.profile is None:
            return
        now = wallclock.perf_counter()
        self.profile[stage] = self.profile.get(stage, 0.0) + now - self.last_tick
        self.last_tick = now


class Simulation:
    """Built from a deck (or from its scene, parameters and damage laws), it holds:

    - `scene`: the reference configuration, bonds and materials (setup.scene);
    - `params`: what the step needs of the deck (setup.parameters);
    - `state`: every array the step reads or writes (solver.fields);
    - `backend`: the kernel builds it calls (solver.backend);
    - `ledger`: the energy balance (solver.energy);
    - the stages, the time-step policy and a stage clock for profiling.
    """

    def __init__(self, deck: Deck | None = None, scene: Scene | None = None, profile: bool = False,
                 serial_builds: bool | None = None, *, params: RunParameters | None = None,
                 damage_laws: list | None = None, backend: Backend | None = None):
        """From a deck, or from a scene with its `params` and `damage_laws`. `serial_builds`
        None: the backend that fits the scene's size (solver.backend.backend_for)."""
        self.scene = s = scene or build_scene(deck)
        self.params = params or RunParameters.from_deck(deck)
        self.damage_laws = compile_damage(deck, s) if damage_laws is None else damage_laws
        self.backend = backend or backend_for(s, serial=serial_builds)
        self.clock = StageClock(profile)
        self.state = st = State(FIELDS, sizes_for(s, self.damage_laws), s)
        self.ledger = EnergyLedger()

        self.ghosts = Ghosts(s, st, self.backend)
        self.deformation = DeformationAndStress(s, st, self.backend)
        self.rate_form = self.deformation.rate_form
        self.correction = Correction(s, st, self.backend, self.ghosts, self.params.h_factor)
        self.contact = Contact(s, st, self.backend)
        one_sided = not all(law.pairs_once for law in self.damage_laws)
        self.forces = BondForces(s, st, self.backend, self.params,
                                 s.reverse if one_sided else np.zeros(0, s.reverse.dtype))
        self.damage_stage = DamageStage(s, st, self.backend, self.damage_laws, self.ghosts, self.correction, self.contact,
                                        self.deformation)
        self.integration = Integration(s, st, self.backend, self.rate_form)
        self.timestep = TimeStepPolicy(s, self.params, self.backend)
        self.hourglass_work, self.damage_work = PowerBook(), PowerBook()

        self.correction.run()
        if self.damage_laws:
            self.damage_stage.compile_first_crack()
        # the grips' velocities are part of the initial state, whose energy is measured after
        # them: booked as boundary work too, what they take from a deck's initial field (a
        # linear ramp over a grip) would count twice, as a drift of the balance
        self.integration.constraints()
        self.compute_forces()
        if self.clock.profile is not None:
            self.clock.profile.clear()  # setup and compilation are not the step's
        self._reset_power_books()
        self.measure_energy()
        self.check_finite()  # a deck can start what no step could (and the check compiles here, not in the loop)

    # ------------------------------------------------------------------ the step

    def step(self, dt: float):
        """One velocity-Verlet step: kick, drift, forces, kick."""
        clock, integration, ledger = self.clock, self.integration, self.ledger
        clock("other")
        integration.kick(0.5 * dt)
        ledger.boundary_work += integration.constraints()
        integration.drift(dt)
        clock("integration and boundaries")
        self.compute_forces(dt)
        # viscous heat: internal energy of rate-form materials, a loss for elastic ones
        ledger.viscous += integration.deposit_heat(dt)
        integration.kick(0.5 * dt)
        ledger.boundary_work += integration.constraints()
        # the work of the non-conservative forces, trapezoidal in time
        ledger.hourglass -= self.hourglass_work.work(integration.power(self.state.hourglass_force), dt)
        if self.damage_laws:
            ledger.damage += self.damage_work.work(integration.power(self.state.withheld_force), dt)
            ledger.fracture += self.damage_stage.take_fracture()
        self.state.time += dt
        clock("integration and boundaries")
        self.state.step += 1

    def compute_forces(self, dt: float = 0.0):
        """Forces at the current positions; rate-form materials advance their
        stress over `dt` with the current (mid-step) velocities."""
        st, clock = self.state, self.clock
        if self.ghosts.active:
            self.ghosts.kinematics()
        if self.damage_laws:
            st.J_before[:] = st.J
        clock("symmetry ghosts")
        self.deformation.run(dt)
        clock("deformation and stress")
        if self.ghosts.active:
            self.ghosts.deformation()
            clock("symmetry ghosts")
        if self.damage_laws and dt > 0.0:
            # not at setup or restore (dt 0): the volume change since the J before
            # would be taken from the fresh J = 1 there, and grow every damaging bond
            self.damage_stage.run(dt)
            clock("damage")
        self.forces.run()
        clock("bond forces")
        if self.contact.active:
            self.contact.run()
            clock("contact")

    def stable_dt(self) -> float:
        return self.timestep.stable_dt(self.state)

    def _reset_power_books(self):
        self.hourglass_work = PowerBook(self.integration.power(self.state.hourglass_force))
        self.damage_work = PowerBook(self.integration.power(self.state.withheld_force) if self.damage_laws else 0.0)

    def measure_energy(self) -> EnergyLedger:
        return self.ledger.measure(self.scene, self.state, self.rate_form)

    @property
    def time(self) -> float:
        return self.state.time

    @property
    def step_count(self) -> int:
        return self.state.step

    @property
    def first_failure(self) -> float | None:
        return self.damage_stage.first_failure

    @property
    def first_cuts(self) -> dict[str, tuple[float, list[float]]]:
        """{body: (time, planes)} of the damaged bodies cut through so far (solver.cuts)."""
        return self.damage_stage.cuts.first

    @property
    def profile(self) -> dict[str, float] | None:
        return self.clock.profile

    def check_finite(self):
        """Raises RunError naming the first particle whose position, velocity or stress
        is not finite."""
        n, st = self.scene.n, self.state
        if not self.backend.count_not_finite(st.x, st.v, st.sigma, n):
            return
        for name, arr in (("velocity", st.v[:n]), ("position", st.x[:n]), ("stress", st.sigma[:n])):
            bad = ~np.isfinite(arr.reshape(n, -1)).all(axis=1)
            if bad.any():
                i = int(np.argmax(bad))
                raise RunError(f"step {st.step} (t = {st.time:.6g} s): {name} of particle {i} "
                               f"(body '{self.scene.body_names[self.scene.body[i]]}') is not finite")

    # ------------------------------------------------------------------ checkpoints

    def checkpoint(self) -> dict:
        """Makes the state's persistent fields what a restart needs and returns the
        checkpoint's attributes besides them: the ledger's accumulated work, the last
        powers of its trapezoidal sums and the time of the first bond failure."""
        if self.damage_laws:
            self.damage_stage.prepare_checkpoint()
        first = self.damage_stage.first_failure
        return {**self.ledger.accumulated(), "hourglass_power": self.hourglass_work.last,
                "damage_power": self.damage_work.last, "first_failure": -1.0 if first is None else first,
                "first_cuts": json.dumps(self.first_cuts)}

    def restore(self, attrs: dict, loaded: set[str]):
        """After io has loaded a checkpoint's persistent fields (`loaded`, by field name)
        and its clock into the state: the ledger and the rest of `checkpoint()` from its
        attributes, and every derived field rebuilt."""
        st = self.state
        if self.damage_laws:
            self.damage_stage.restore()
            if attrs.get("first_failure", -1.0) >= 0.0:
                self.damage_stage.first_failure = float(attrs["first_failure"])
            cuts = self.damage_stage.cuts
            cuts.first.update({name: (t, planes) for name, (t, planes) in json.loads(attrs.get("first_cuts", "{}")).items()})
            cuts.rebuild(st.damage, st.time)
        self.contact.invalidate()
        self.ledger.restore(attrs)
        # the force was taken with the mid-step velocity, which viscosity reads: the pass
        # at dt 0 rebuilds what the force derives from, and the checkpoint's force stays;
        # and the rows whose bond set changed in the last step keep their flag
        # (solver.fields says why each of the others is kept)
        n = self.scene.n
        kept = {name: getattr(st, name)[:n].copy() for name in KEPT_OVER_RESTORE if name in loaded}
        self.correction.run()
        self.compute_forces()
        for name, values in kept.items():  # older checkpoints lack some: the pass at dt 0 stands in
            getattr(st, name)[:n] = values
        if self.ghosts.active:
            self.ghosts.deformation()  # the ghosts' copies of J and the sound speed
        self._reset_power_books()
        if "hourglass_power" in attrs:
            self.hourglass_work.last = float(attrs["hourglass_power"])
            self.damage_work.last = float(attrs["damage_power"])
        self.measure_energy()
