"""The time-step policy, in one place (docs/architecture.md §3.8).

The step is the smaller of the CFL limit on the wave speed and a fixed fraction
(setup.scene.SPRING_SAFETY) of the stability limit of the stiffest penalty
spring, hourglass or contact, capped by the deck's `time.dt` when it gives one.
"""

from __future__ import annotations

import numpy as np

from ..core.forces import hourglass_stiffness
from ..setup.scene import SPRING_SAFETY, contact_springs


class TimeStepPolicy:
    def __init__(self, scene, params, backend):
        self.scene = scene
        self.cfl = params.cfl
        self.dt_max = params.dt_max
        self._wave_dt = backend.wave_dt
        self.has_contact = len(scene.contact_candidates) > 0
        self.hourglass_limit = self._hourglass_dt(params.hourglass_coefficient)

    def _hourglass_dt(self, coefficient: float) -> float:
        if coefficient == 0.0:
            return np.inf
        s = self.scene
        k = np.zeros(s.n)
        hourglass_stiffness(s.volume, s.offsets, s.neighbours, s.hourglass_weight, s.n, s.hourglass_modulus,
                            coefficient, k)
        # Gershgorin bound of the springs' highest frequency, for each particle
        omega = np.sqrt(2.0 * np.max(k / s.mass))
        return SPRING_SAFETY * 2.0 / omega

    def spring_dt(self, touching: np.ndarray) -> float:
        """Half the stability limit of the stiffest spring: hourglass, or contact with as
        many contacts as the most crowded particle had in the last force pass (fragments
        of a broken body can press one particle from all sides)."""
        if not self.has_contact:
            return self.hourglass_limit
        s = self.scene
        crowd = max(int(touching.max(initial=0)), contact_springs(s.dim))
        return min(s.contact_dt * np.sqrt(contact_springs(s.dim) / crowd), self.hourglass_limit)

    def stable_dt(self, state) -> float:
        s = self.scene
        dt = min(self.cfl * self._wave_dt(s.h, state.sound_speed, state.v, s.n), self.spring_dt(state.touching))
        if self.dt_max is not None:
            dt = min(dt, self.dt_max)
        return float(dt)

    def limiting(self, state) -> str:
        """Which limit sets the step now, and at which particle: for a run that stops
        because the step shrank (or was never going to end)."""
        s = self.scene
        n = s.n
        speed = speeds(state.v[:n])
        with np.errstate(all="ignore"):
            wave = self.cfl * s.h[:n] / (state.sound_speed[:n] + speed)
        i = int(np.nanargmin(wave)) if np.isfinite(wave).any() else 0
        springs = self.spring_dt(state.touching)
        where = f"particle {i} (body '{s.body_names[s.body[i]]}')"
        if not np.isfinite(wave[i]) or wave[i] <= springs:
            return (f"the CFL limit at {where}: sound speed {state.sound_speed[i]:.4g} m/s, "
                    f"speed {speed[i]:.4g} m/s, h {s.h[i]:.4g} m")
        if springs == self.hourglass_limit:
            return f"the hourglass springs' limit ({self.hourglass_limit:.4g} s)"
        crowd = int(np.argmax(state.touching[:n]))
        return (f"the contact springs' limit at particle {crowd} (body '{s.body_names[s.body[crowd]]}', "
                f"pressed by {int(state.touching[crowd])})")


def speeds(v: np.ndarray) -> np.ndarray:
    """|v| of each row, without overflow for speeds past 1e154 (hostile decks reach them)."""
    largest = np.abs(v).max(axis=1, initial=0.0)
    with np.errstate(all="ignore"):
        scaled = np.where(largest[:, None] > 0, v / np.where(largest > 0, largest, 1.0)[:, None], 0.0)
        return largest * np.sqrt(np.einsum("ij,ij->i", scaled, scaled))
