"""The particle updates of a velocity-Verlet step, and the sums the energy balance
takes from them. One pass each, threaded like the bond passes: in numpy the kicks,
the drift and the power sums were a dozen passes over temporaries, and at 50^3 on two
threads they had become 6 % of a step that ran on one core only."""

import numpy as np
from numba import prange

from .._jit import jit
from ..materials.base import INTERNAL_ENERGY


@jit(parallel=True)
def kick(v, force, mass, half_dt, n):
    """v += half_dt f / m for the real particles."""
    for i in prange(n):
        scale = half_dt / mass[i]
        for a in range(3):
            v[i, a] += scale * force[i, a]


@jit(parallel=True)
def drift(x, v, dt, n):
    """x += dt v for the real particles."""
    for i in prange(n):
        for a in range(3):
            x[i, a] += dt * v[i, a]


@jit(parallel=True)
def deposit_heat(viscous_heat, dt, rate_form, volume, material_state, n):
    """The viscous heat of the step: into the internal energy per reference volume of
    rate-form particles; the rest, which elastic materials cannot store, is returned."""
    lost = 0.0
    for i in prange(n):
        heat = dt * viscous_heat[i]
        if rate_form[i]:
            material_state[i, INTERNAL_ENERGY] += heat / volume[i]
        else:
            lost += heat
    return lost


@jit(parallel=True)
def power(f, v, n):
    """sum_i f_i . v_i over the real particles."""
    total = 0.0
    for i in prange(n):
        total += f[i, 0] * v[i, 0] + f[i, 1] * v[i, 1] + f[i, 2] * v[i, 2]
    return total


@jit(parallel=True)
def wave_dt(h, sound_speed, v, n):
    """min_i h_i / (c_i + |v_i|): the CFL limit before its factor."""
    smallest = np.inf
    for i in prange(n):
        speed = np.sqrt(v[i, 0] * v[i, 0] + v[i, 1] * v[i, 1] + v[i, 2] * v[i, 2])
        smallest = min(smallest, h[i] / (sound_speed[i] + speed))
    return smallest


@jit(parallel=True)
def count_not_finite(x, v, sigma, n):
    """How many real particles have a position, velocity or stress that is not finite:
    checked every step, before the gauges read them, so a NaN is reported at the step
    that made it. x - x is NaN for inf and NaN alike, and one sum per row tests all."""
    bad = 0
    for i in prange(n):
        total = 0.0
        for a in range(3):
            total += (x[i, a] - x[i, a]) + (v[i, a] - v[i, a])
            for b in range(3):
                total += sigma[i, a, b] - sigma[i, a, b]
        if total != 0.0:
            bad += 1
    return bad
