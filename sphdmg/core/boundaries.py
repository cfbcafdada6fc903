"""Symmetry planes (mirror ghosts) and velocity constraints."""

from numba import prange

from .._jit import jit


@jit(parallel=True)
def mirror_kinematics(x, v, n_real, source, R, t):
    """Ghost g is the image of real particle source[g]: x_g = R_g x + t_g, v_g = R_g v."""
    for g in prange(len(source)):
        s = source[g]
        i = n_real + g
        for a in range(3):
            x[i, a] = R[g, a, 0] * x[s, 0] + R[g, a, 1] * x[s, 1] + R[g, a, 2] * x[s, 2] + t[g, a]
            v[i, a] = R[g, a, 0] * v[s, 0] + R[g, a, 1] * v[s, 1] + R[g, a, 2] * v[s, 2]


@jit(parallel=True)
def mirror_tensor(T, n_real, source, R):
    """Mirror a per-particle tensor onto the ghosts: T_g = R_g T_s R_g^T."""
    for g in prange(len(source)):
        s = source[g]
        i = n_real + g
        for a in range(3):
            for b in range(3):
                acc = 0.0
                for c in range(3):
                    for d in range(3):
                        acc += R[g, a, c] * T[s, c, d] * R[g, b, d]
                T[i, a, b] = acc


@jit
def impose_velocity(v, mass, index, mask, value):
    """Set constrained velocity components; returns the work of the constraint:
    its impulse m (v_set - v) times the imposed velocity. A fixed particle does no
    work, whatever kick the step gave it before the reset."""
    work = 0.0
    for q in range(len(index)):
        i = index[q]
        for a in range(3):
            if mask[q, a]:
                work += mass[i] * (value[q, a] - v[i, a]) * value[q, a]
                v[i, a] = value[q, a]
    return work
