"""The energy ledger: the one place the run's energy is booked.

Its fields are the keys of /energy in the result file (with `time` and `total`).
The conservative terms are measured from the state when asked; the work of the
non-conservative forces is accumulated step by step, trapezoidal in time, and
kept in checkpoints (ACCUMULATED).
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from ..materials.base import INTERNAL_ENERGY

# the terms a checkpoint keeps: the rest is measured from the state
ACCUMULATED = ("hourglass", "viscous", "damage", "fracture", "boundary_work")


@dataclass
class EnergyLedger:
    kinetic: float = 0.0
    strain: float = 0.0  # elastic strain energy
    internal: float = 0.0  # internal energy of rate-form (plastic, EOS) materials
    contact: float = 0.0
    hourglass: float = 0.0  # work absorbed by the hourglass springs
    viscous: float = 0.0  # artificial-viscosity heat of elastic materials (rate-form ones keep it as internal energy)
    # work the damaged part of the bond forces did not do: F and the stored energy count a
    # damaging bond whole, its force only by (1 - w)
    damage: float = 0.0
    # strain energy that left with failed bonds: F jumps when a bond leaves it, and debris stores none
    fracture: float = 0.0
    boundary_work: float = 0.0  # work done on the body by imposed velocities

    @property
    def total(self) -> float:
        return (self.kinetic + self.strain + self.internal + self.contact + self.hourglass + self.viscous + self.damage
                + self.fracture)

    def measure(self, scene, state, rate_form: np.ndarray) -> "EnergyLedger":
        """The conservative terms at the state as it is."""
        n = scene.n
        self.kinetic = 0.5 * float(np.einsum("i,ij,ij->", scene.mass, state.v[:n], state.v[:n]))
        elastic = ~rate_form
        self.strain = float(scene.volume[:n][elastic] @ state.stored_energy[elastic])
        self.internal = float(scene.volume[:n][rate_form] @ state.material_state[rate_form, INTERNAL_ENERGY])
        self.contact = float(np.sum(state.contact_energy[:n]))
        return self

    def accumulated(self) -> dict[str, float]:
        return {key: getattr(self, key) for key in ACCUMULATED}

    def restore(self, attrs: dict):
        for key in ACCUMULATED:
            if key in attrs:  # checkpoints written before `damage` or `fracture` was booked lack them
                setattr(self, key, float(attrs[key]))


# the columns of /energy, in the order they are written
KEYS = ("time",) + tuple(f.name for f in fields(EnergyLedger)) + ("total",)


class PowerBook:
    """The work of one non-conservative force, trapezoidal in time: each step books
    the mean of the power at its start and at its end."""

    def __init__(self, power: float = 0.0):
        self.last = power

    def work(self, power: float, dt: float) -> float:
        work = 0.5 * dt * (self.last + power)
        self.last = power
        return work
