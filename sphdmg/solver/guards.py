"""Runtime guards: a run that runs away stops, naming the cause, instead of stepping
forever or blowing up in silence (docs/architecture.md §2.4). The limits are the
deck's `guards` (setup.parameters.RunParameters); the run loop asks before each step
and at each energy sample, and writes the last good state before it stops."""

from __future__ import annotations

import numpy as np

from .simulation import RunError
from .timestep import speeds


class GuardError(RunError):
    """A guard tripped; the state is finite and at the end of a step, so it is checkpointed."""


class Guards:
    def __init__(self, params, timestep, first_dt: float, energy_initial: float):
        self.params, self.timestep = params, timestep
        self.first_dt, self.energy_initial = first_dt, energy_initial
        self.floor = params.dt_floor * first_dt
        with np.errstate(all="ignore"):
            self.estimate = params.end_time / first_dt if first_dt > 0 else np.inf
        self.most_steps = min(params.max_steps, max(params.step_factor * self.estimate, 1000))

    def before_run(self, state):
        """A run whose first step promises more steps than guards.max_steps never starts."""
        if not self.estimate <= self.params.max_steps:
            raise GuardError(f"the run would take about {self.estimate:.3g} steps (end time {self.params.end_time:.4g} s "
                             f"/ first time step {self.first_dt:.4g} s), more than guards.max_steps = "
                             f"{self.params.max_steps}; the time step is set by {self.timestep.limiting(state)}")

    def before_step(self, state, dt: float):
        if not dt >= self.floor:
            raise GuardError(f"step {state.step} (t = {state.time:.6g} s): the time step {dt:.4g} s fell below "
                             f"guards.dt_floor = {self.params.dt_floor:g} times the first one ({self.first_dt:.4g} s); "
                             f"it is set by {self.timestep.limiting(state)}")
        if state.step >= self.most_steps:
            raise GuardError(f"step {state.step} (t = {state.time:.6g} s): {state.step} steps, where about "
                             f"{self.estimate:.3g} were estimated at the start (guards.step_factor = "
                             f"{self.params.step_factor:g}, guards.max_steps = {self.params.max_steps}); the time step "
                             f"is {dt:.4g} s now, set by {self.timestep.limiting(state)}")

    def energy(self, scene, state, ledger):
        """The total energy, less the work the boundaries did, may not rise past
        guards.energy_growth of the initial (or of the boundary work, where that is
        larger), and neither the hourglass springs nor viscosity may give the motion that much.
        Measured against what the run started with and was given, never against the
        energy in motion now, which is what grows in a run that runs away; and the
        terms one by one, because a spring that pumps energy in books it as negative
        absorbed work, which keeps the total flat."""
        scale = max(abs(self.energy_initial), abs(ledger.boundary_work))
        if scale == 0.0:
            return
        limit = self.params.energy_growth * scale
        rise = ledger.total - ledger.boundary_work - self.energy_initial
        # the terms that only take energy from the motion (damage's withheld work may give some back)
        given = {name: -getattr(ledger, name) for name in ("hourglass", "viscous")}
        source, amount = max(given.items(), key=lambda item: item[1])
        if rise <= limit and amount <= limit:
            return
        speed = speeds(state.v[: scene.n])
        i = int(np.nanargmax(speed)) if np.isfinite(speed).any() else 0
        if rise > limit:
            what = (f"the total energy rose by {100 * rise / scale:.4g} % (from {self.energy_initial:.6g} J to "
                    f"{ledger.total:.6g} J, boundary work {ledger.boundary_work:.4g} J)")
        else:
            what = (f"the {source} term gave the motion {amount:.4g} J, {100 * amount / scale:.4g} % of "
                    f"{'the initial energy' if scale == abs(self.energy_initial) else 'the boundary work'}")
        raise GuardError(f"step {state.step} (t = {state.time:.6g} s): {what}, past guards.energy_growth = "
                         f"{100 * self.params.energy_growth:g} %; the fastest particle is {i} (body "
                         f"'{scene.body_names[scene.body[i]]}') at {speed[i]:.4g} m/s")
