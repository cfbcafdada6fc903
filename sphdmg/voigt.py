"""The one Voigt order of sphdmg: xx, yy, zz, yz, xz, xy (11, 22, 33, 23, 13, 12 in
material axes), with engineering shear strains where a strain is meant.

Every 6-vector of a symmetric tensor follows it: the stiffness matrices
(materials), the stress slots of a damage law's quantity row (hookspecs.Q), the
stress of snapshots and checkpoints, the gauge quantities. On the ground floor:
it imports nothing from sphdmg, so io and the kernels can both read it.
Module-level tuples of ints, so numba kernels read them as constants.
"""

#: Voigt index -> tensor (row, column)
VOIGT = ((0, 0), (1, 1), (2, 2), (1, 2), (0, 2), (0, 1))
VOIGT_ROW = tuple(a for a, _ in VOIGT)  # (0, 1, 2, 1, 0, 0)
VOIGT_COLUMN = tuple(b for _, b in VOIGT)  # (0, 1, 2, 2, 2, 1)

#: component names, in Voigt order
COMPONENTS = ("xx", "yy", "zz", "yz", "xz", "xy")

#: the gauge quantities of the stress, in Voigt order, and their (row, column)
STRESS_QUANTITIES = tuple(f"stress_{c}" for c in COMPONENTS)
STRESS_INDEX = dict(zip(STRESS_QUANTITIES, VOIGT))
