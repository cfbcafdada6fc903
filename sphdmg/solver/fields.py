"""The fields of a run's state (sphdmg.state): the one list of what a step holds.

Persistent fields are what a checkpoint keeps; everything else the run rebuilds
after a restore (Simulation.restore). A field with a feature has no rows in a
scene without it, which is how a scene skips what it does not need
(docs/architecture.md §7.2).
"""

from __future__ import annotations

import numpy as np

from ..materials.base import N_STATE, SOUND_SPEED, VOLUME_RATIO
from ..state import BONDS, PARTICLES, WITH_GHOSTS, Field, Sizes

# features a scene may use
DAMAGE = "damage"  # a body has damage laws
MEASURES = "particle measures"  # a law reads the von Mises or largest principal stress
SCREEN = "screen"  # a monotone criterion, or one with a row bound, lets the damage stage skip rows
AREA = "bond area"  # a law reads the interaction area


def _material_state(state, scene):
    initial = np.zeros(state.material_state.shape)
    initial[:, VOLUME_RATIO] = 1.0
    initial[:, SOUND_SPEED] = scene.wave_speed[: scene.n]
    return initial


def _initial_velocity(state, scene):
    v = np.zeros(state.v.shape)
    v[: scene.n] = scene.velocity
    return v


FIELDS = (
    # ------------------------------------------------------------ persistent
    Field("x", WITH_GHOSTS, (3,), persistent=True, initial=lambda state, scene: scene.X, checkpoint_name="position",
          doc="current position"),
    Field("v", WITH_GHOSTS, (3,), persistent=True, initial=_initial_velocity, checkpoint_name="velocity"),
    # kept: taken with the mid-step velocity, which viscosity reads, so a restore cannot rebuild it
    Field("force", PARTICLES, (3,), persistent=True, since_version=1, doc="internal and contact force"),
    Field("damage", BONDS, persistent=True, doc="bond damage, 1 = broken"),
    Field("deviator", PARTICLES, (3, 3), persistent=True, doc="stress deviator of rate-form materials"),
    Field("material_state", PARTICLES, ("material_state",), persistent=True, initial=_material_state,
          doc="per-particle state of the material model (columns: materials.base)"),
    Field("damaging", BONDS, dtype=np.bool_, persistent=True, feature=DAMAGE, doc="bond past initiation"),
    Field("bond_state", BONDS, ("bond_state",), persistent=True, feature=DAMAGE, doc="damage laws' state per bond"),
    # rows whose last F rests on other bonds or another L^-1 than the next will (core.kinematics:
    # the others take their rate from the change of F). Kept: a restore rebuilds F on the
    # new bonds, and would lose which rows the next step must not difference
    Field("rate_from_velocities", PARTICLES, dtype=np.bool_, persistent=True, initial=True, since_version=2),
    # the mode that started each bond's damage, and each particle's first (Scene.failure_modes, 1-based; 0 none):
    # set when a bond starts, which a restore cannot see again
    Field("bond_mode", BONDS, dtype=np.int8, persistent=True, feature=DAMAGE, since_version=3,
          doc="failure mode that started the bond's damage"),
    Field("failure_mode", PARTICLES, dtype=np.int8, persistent=True, feature=DAMAGE, since_version=3,
          doc="failure mode of the particle's first damaging bond"),
    # where the ends of a failed bond start to touch (core.contact): set when the bond fails, at
    # positions a restore no longer has. A checkpoint from before lets them touch at the contact distance
    Field("contact_rest", BONDS, dtype=np.float32, persistent=True, feature=DAMAGE, since_version=4,
          initial=np.inf, doc="distance of a failed bond's ends when it failed"),
    # ------------------------------------------------------------ derived
    Field("Linv", WITH_GHOSTS, (3, 3), doc="inverse of the reference correction L"),
    Field("supported", WITH_GHOSTS, dtype=np.bool_, doc="L is well conditioned: F is defined"),
    Field("F", WITH_GHOSTS, (3, 3), initial=lambda state, scene: np.eye(3), doc="deformation gradient"),
    # kept, as the two below: the step ends with the values of its deformation pass, which ran
    # before its damage stage changed the bonds, and a restore, whose pass runs on the new
    # bonds, cannot rebuild them (the next step's volume change, time step and energy read them)
    Field("J", WITH_GHOSTS, persistent=True, initial=1.0, since_version=2, doc="det F"),
    Field("M", WITH_GHOSTS, (3, 3), doc="P L^-1, what the force pass reads"),
    # ghosts' rows are mirrored only when damage laws read them
    Field("sigma", WITH_GHOSTS, (3, 3), doc="Cauchy stress"),
    Field("stored_energy", PARTICLES, persistent=True, since_version=2,
          doc="elastic strain or internal energy per reference volume"),
    Field("sound_speed", WITH_GHOSTS, persistent=True, since_version=2, initial=lambda state, scene: scene.wave_speed),
    Field("hourglass_force", PARTICLES, (3,)),
    Field("viscous_heat", PARTICLES),
    Field("contact_energy", WITH_GHOSTS),
    Field("touching", WITH_GHOSTS, dtype=np.int64, doc="contacts each particle pressed in the last force pass"),
    Field("row_damaging", PARTICLES, dtype=np.bool_, feature=DAMAGE,
          doc="rows with a bond still growing, never screened"),
    Field("failed", BONDS, dtype=np.bool_, feature=DAMAGE, doc="bonds that reached damage 1 in this stage"),
    Field("J_before", WITH_GHOSTS, initial=1.0, feature=DAMAGE, doc="J before this step's deformation pass"),
    Field("withheld_force", PARTICLES, (3,), feature=DAMAGE, doc="the force damage took off the bonds"),
    Field("von_mises", WITH_GHOSTS, feature=MEASURES),
    Field("max_principal", WITH_GHOSTS, feature=MEASURES),
    Field("tension", WITH_GHOSTS, feature=SCREEN, doc="bound of any bond's traction at the particle"),
    # float32 is ample for an area and halves the array (memory per particle, docs/architecture.md §7.3)
    Field("bond_area", BONDS, dtype=np.float32, feature=AREA),
)


def sizes_for(scene, damage_laws) -> Sizes:
    features = set()
    if damage_laws:
        features.add(DAMAGE)
        if any(law.needs("von_mises") or law.needs("max_principal") for law in damage_laws):
            features.add(MEASURES)
        if any(law.screened for law in damage_laws):
            features.add(SCREEN)
        if any(law.needs("area") for law in damage_laws):
            features.add(AREA)
    widths = {"bond_state": max([1] + [law.state_size for law in damage_laws]), "material_state": N_STATE}
    return Sizes(scene.n, scene.n_total, scene.n_bonds, frozenset(features), widths)
