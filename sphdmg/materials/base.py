"""What a material model is to the rest of sphdmg: the columns of `material_state`
and the small interface (`MaterialModel`) a model file fills in.

A model is one file of this package (or of a plugin) that defines its deck config,
its kernel, and a module-level ``MODELS`` tuple of `MaterialModel`s; the table
(`sphdmg.materials.models`) finds it there, and the registry's
``register_materials`` hook finds a plugin's. Kept light: the kernels import the
column numbers from here.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

# ---------------------------------------------------------------- material_state

# Columns of `material_state`, one row of N_STATE floats per real particle, zero but
# VOLUME_RATIO (1) and SOUND_SPEED (the material's wave speed bound) at the start. A
# rate-form model owns the row of its particles; the core reads INTERNAL_ENERGY (the
# viscous heat of the step goes into it, the energy ledger sums it) and SOUND_SPEED
# (the time step, rebuilt from it on restore). Module-level ints: numba compiles them
# in as constants. The order is that of checkpoints: append, never reorder.
PLASTIC_STRAIN = 0  # equivalent plastic strain
INTERNAL_ENERGY = 1  # per unit reference volume
PRESSURE = 2  # of the last update
VOLUME_RATIO = 3  # J = det F of the last update
SOUND_SPEED = 4  # (K + 4/3 G) / rho, of the last update
N_STATE = 5

# ---------------------------------------------------------------- the interface


def no_parameters(config) -> np.ndarray:
    return np.zeros(0)


@dataclass(frozen=True)
class MaterialModel:
    """A material model as the table holds it.

    name
        what a deck writes in a material's ``model``
    config
        the pydantic model of such a material: ``model: Literal[name]``, a
        ``density``, ``extra="forbid"`` (derive from ``sphdmg.deck.models.Model``)
    kernel
        the model's stress update in the deformation pass: a module-level
        ``@jit(inline=True)`` function, the same for every model,

        ``stress(i, mat, F, Fdot, dt, axes, stiffness, params, deviator, state,
        sigma, sound_speed, stored_energy, P, work) -> None``

        for real particle ``i`` of material ``mat``: F its deformation gradient,
        Fdot its rate (rate-form models only; anything else otherwise), dt the
        step (0 at setup and restore: advance nothing, rebuild sigma and P from
        the state as it is). The arrays are whole (``axes[i]``, ``stiffness[mat]``,
        ``params[mat]``, ``deviator[i]``, ``state[i]`` are the particle's, its
        material's), so a model that reads one pays nothing for the others. It
        writes the Cauchy stress ``sigma[i]``, the first Piola-Kirchhoff stress
        into the 3x3 scratch ``P`` and the energy it stores per reference volume
        into ``stored_energy[i]`` (the kernel writes it, rather than returning
        it, so that the built-in models compile to the same code as the pass
        that called them by name), and may update ``deviator[i]``, ``state[i]``
        and ``sound_speed[i]``. ``work`` is (6, 3, 3) scratch of the caller's.
        Models that share a kernel (isotropic and orthotropic elasticity)
        share its branch in the pass.
    stiffness
        ``config -> C``, 6x6 in the material axes (Voigt order of sphdmg.voigt,
        engineering shear strains): the stress for an elastic model; for a
        rate-form one the isotropic stiffness of its initial elastic response.
        It gives the wave speed bound sqrt(max C_aa / density) and the contact
        springs' modulus max C_aa.
    hourglass_modulus
        ``config -> float``, the one modulus that scales a particle's hourglass springs
    parameters
        ``config -> float64 row`` the kernel reads as ``params[mat]`` (rows of a
        scene's materials are padded with zeros to the longest)
    rate_form
        the stress advances from the rate of F (the pass then computes Fdot) and
        keeps ``material_state`` (see its columns above)
    needs_axes
        the model reads material axes: a body of it needs ``axes`` or a laminate
    """

    name: str
    config: type
    kernel: Callable
    stiffness: Callable[[object], np.ndarray]
    hourglass_modulus: Callable[[object], float]
    parameters: Callable[[object], np.ndarray] = no_parameters
    rate_form: bool = False
    needs_axes: bool = False

    def wave_speed(self, config) -> float:
        """Largest longitudinal wave speed of the material."""
        return float(np.sqrt(np.max(np.diag(self.stiffness(config))[:3]) / config.density))
