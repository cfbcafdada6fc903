"""Bond forces: the interaction-area momentum equation and hourglass control.

The force of bond ij on i is (1 - w_ij) V_i V_j (P_i L_i^-1 + P_j L_j^-1) grad W_ij,
which is (1 - w_ij)(P_i A_ij - P_j A_ji) with A_ij = V_i V_j L_i^-1 grad W_ij
(eqs. 15, 18 in the Total-Lagrangian form). Bond ij and ji give equal and
opposite forces, so each pair is computed once, from its lower index, and added
to both ends: half the arithmetic of a pass over every row, and linear momentum
is conserved to round-off by construction.

Adding to the other end writes someone else's row, so threads take rows in slabs
at least one bond span wide (setup.neighbours.pair_slabs): a slab writes only its
own rows and the next slab's, and the even slabs run together, then the odd ones.
Each row receives its sums in the same order on any number of threads. On the
bench scene the pass took 11.6 ns a bond on one core, against 22.6 over every row;
with row i's terms in locals and the SLP vectoriser (sphdmg._jit) it takes 10.2.
"""

import numpy as np
from numba import prange

from .._jit import jit
from .kernel import norms, shape_and_slope


@jit(parallel=True, superword=True)
def bond_forces(x, v, X, volume, density, J, sound_speed, offsets, upper, neighbours, reverse, slab_width, damage,
                gradient_weight, hourglass_weight, h, dim, n, M, F, supported, hourglass_modulus,
                hourglass_coefficient, viscosity_linear, viscosity_quadratic, force, hourglass_force, viscous_heat,
                withheld_force):
    """Internal force on every real particle, its hourglass part (whose work the energy
    balance books) and the heat its viscous part dissipates.

    A pair acts with the larger damage of its two bonds, as core.damage.symmetrise
    would leave them: a law whose quantities differ at the two ends (material axes,
    core.damage.ONE_SIDED) can grow them apart between failures. Where no law can,
    `reverse` is empty and the pair reads its lower row's bond alone.

    `withheld_force` (when it has rows) gets the part of the stress force that bond
    damage takes away, sum_j w_ij (P_i A_ij - P_j A_ji). F and the stored energy still
    count a damaging bond whole, so the work of this part is the energy the
    balance must book as damage (Simulation.step); on a body whose F and L weigh the
    damage (`kinematics: damaged`) they do not, and BondForces drops its rows.

    Hourglass control (Ganzenmueller 2015): the current bond x_ij is compared with
    the one the two particles' F predict, 1/2 (F_i + F_j) X_ij; the mismatch along
    the bond is pushed back by a spring scaled by the kernel and the modulus.

    Artificial viscosity (Monaghan, linear + quadratic): a pressure
    Pi_ij = (-a c mu + b mu^2) / rho between approaching particles,
    mu = h v_ij.x_ij / (r^2 + 0.01 h^2), acting along the current bond. The power
    it dissipates, f_ij . (v_j - v_i), is shared equally as heat by i and j.
    h is the lower end's; a body has one h, and bonds join one body only.

    A particle that has lost its support (or turned inside out) has no F: the hourglass
    prediction and the density then come from the other end alone, and a bond
    between two such particles has neither term, or F = 0 would pull the
    fragments together. A ghost has no row: its pairs are computed from the real
    end only, and their force on the ghost is dropped.
    """
    viscous = viscosity_linear > 0.0 or viscosity_quadratic > 0.0
    hourglass = hourglass_coefficient > 0.0
    withheld = len(withheld_force) > 0
    one_sided = len(reverse) > 0
    # current density, 0 for a particle without F: read per bond, so computed once per particle
    current_density = np.empty(len(J))
    for i in prange(len(J)):
        current_density[i] = density[i] / J[i] if supported[i] and J[i] > 0.0 else 0.0
    for i in prange(n):
        for a in range(3):
            force[i, a] = hourglass_force[i, a] = 0.0
            if withheld:
                withheld_force[i, a] = 0.0
        viscous_heat[i] = 0.0
    slabs = (n + slab_width - 1) // slab_width
    for parity in range(2):
        for t in prange((slabs - parity + 1) // 2):
            slab = 2 * t + parity
            for i in range(slab * slab_width, min(n, (slab + 1) * slab_width)):
                hi = h[i]
                inv_h = 1.0 / hi
                dw_norm = norms(hi, dim)[1]
                Vi = volume[i]
                rho_i = current_density[i]
                active_i = rho_i > 0.0
                f0 = f1 = f2 = 0.0
                q0 = q1 = q2 = 0.0
                p0 = p1 = p2 = 0.0
                heat = 0.0
                w0 = w1 = w2 = 0.0
                # row i's terms as locals: LLVM cannot tell that the stores into row j
                # miss them, and would load them again for every pair (2.5 % of the pass)
                Mi00, Mi01, Mi02 = M[i, 0, 0], M[i, 0, 1], M[i, 0, 2]
                Mi10, Mi11, Mi12 = M[i, 1, 0], M[i, 1, 1], M[i, 1, 2]
                Mi20, Mi21, Mi22 = M[i, 2, 0], M[i, 2, 1], M[i, 2, 2]
                Fi00, Fi01, Fi02 = F[i, 0, 0], F[i, 0, 1], F[i, 0, 2]
                Fi10, Fi11, Fi12 = F[i, 1, 0], F[i, 1, 1], F[i, 1, 2]
                Fi20, Fi21, Fi22 = F[i, 2, 0], F[i, 2, 1], F[i, 2, 2]
                Xi0, Xi1, Xi2 = X[i, 0], X[i, 1], X[i, 2]
                xi0, xi1, xi2 = x[i, 0], x[i, 1], x[i, 2]
                vi0, vi1, vi2 = v[i, 0], v[i, 1], v[i, 2]
                hm_i = hourglass_modulus[i]
                c_i = sound_speed[i]
                m_i = density[i] * Vi
                for k in range(upper[i], offsets[i + 1]):
                    w = damage[k]
                    if one_sided:
                        r = reverse[k]
                        if r >= 0 and damage[r] > w:
                            w = damage[r]
                    intact = 1.0 - w
                    if intact <= 0.0:
                        continue
                    j = neighbours[k]
                    real_j = j < n
                    d0, d1, d2 = X[j, 0] - Xi0, X[j, 1] - Xi1, X[j, 2] - Xi2
                    VV = Vi * volume[j]
                    s = VV * gradient_weight[k]
                    g0, g1, g2 = s * d0, s * d1, s * d2
                    t0 = ((Mi00 + M[j, 0, 0]) * g0 + (Mi01 + M[j, 0, 1]) * g1
                          + (Mi02 + M[j, 0, 2]) * g2)
                    t1 = ((Mi10 + M[j, 1, 0]) * g0 + (Mi11 + M[j, 1, 1]) * g1
                          + (Mi12 + M[j, 1, 2]) * g2)
                    t2 = ((Mi20 + M[j, 2, 0]) * g0 + (Mi21 + M[j, 2, 1]) * g1
                          + (Mi22 + M[j, 2, 2]) * g2)
                    # the force on i, and on j when j has a row; hourglass and viscous
                    # terms add to it below
                    b0, b1, b2 = intact * t0, intact * t1, intact * t2
                    f0 += b0
                    f1 += b1
                    f2 += b2
                    if withheld and w > 0.0:
                        w0 += w * t0
                        w1 += w * t1
                        w2 += w * t2
                        if real_j:
                            withheld_force[j, 0] -= w * t0
                            withheld_force[j, 1] -= w * t1
                            withheld_force[j, 2] -= w * t2
                    rho_j = current_density[j]
                    active_j = rho_j > 0.0
                    if (hourglass or viscous) and (active_i or active_j):
                        wi = 0.5 if active_j else 1.0
                        wi = wi if active_i else 0.0
                        wj = 1.0 - wi
                        x0, x1, x2 = x[j, 0] - xi0, x[j, 1] - xi1, x[j, 2] - xi2
                        # floored so that two particles pressed onto one point give no 0/0
                        rsq = max(x0 * x0 + x1 * x1 + x2 * x2, 1e-24 * hi * hi)
                        if hourglass:
                            # what the ends' F predict for the current bond, less the bond
                            e0 = (wi * (Fi00 * d0 + Fi01 * d1 + Fi02 * d2)
                                  + wj * (F[j, 0, 0] * d0 + F[j, 0, 1] * d1 + F[j, 0, 2] * d2) - x0)
                            e1 = (wi * (Fi10 * d0 + Fi11 * d1 + Fi12 * d2)
                                  + wj * (F[j, 1, 0] * d0 + F[j, 1, 1] * d1 + F[j, 1, 2] * d2) - x1)
                            e2 = (wi * (Fi20 * d0 + Fi21 * d1 + Fi22 * d2)
                                  + wj * (F[j, 2, 0] * d0 + F[j, 2, 1] * d1 + F[j, 2, 2] * d2) - x2)
                            # the mismatch along the bond is (e . x)/r (> 0: j sits closer than F
                            # predicts) and it pushes along x/r, so only r^2 is needed
                            stiffness = (hourglass_coefficient * 0.5 * (hm_i + hourglass_modulus[j])
                                         * intact * VV * hourglass_weight[k])
                            c = -stiffness * (e0 * x0 + e1 * x1 + e2 * x2) / rsq
                            q0 += c * x0
                            q1 += c * x1
                            q2 += c * x2
                            b0, b1, b2 = b0 + c * x0, b1 + c * x1, b2 + c * x2
                            if real_j:
                                hourglass_force[j, 0] -= c * x0
                                hourglass_force[j, 1] -= c * x1
                                hourglass_force[j, 2] -= c * x2
                        if viscous:
                            approach = ((v[j, 0] - vi0) * x0 + (v[j, 1] - vi1) * x1
                                        + (v[j, 2] - vi2) * x2)
                            # receding pairs get Pi = 0 through approach = 0, without a branch that
                            # round-off velocities make unpredictable
                            approach = min(approach, 0.0)
                            length = np.sqrt(rsq)
                            den = rsq + 0.01 * hi * hi
                            rho = wi * rho_i + wj * rho_j
                            c_ij = 0.5 * (c_i + sound_speed[j])
                            # m_i m_j Pi grad W(x_ij), pushing i away from j, with mu = h approach / den,
                            # over one division
                            c = (intact * m_i * density[j] * volume[j] * dw_norm
                                 * shape_and_slope(length * inv_h)[1] * hi * approach
                                 * (viscosity_quadratic * hi * approach - viscosity_linear * c_ij * den)
                                 / (den * den * rho * length))
                            p0 += c * x0
                            p1 += c * x1
                            p2 += c * x2
                            heat += 0.5 * c * approach
                            b0, b1, b2 = b0 + c * x0, b1 + c * x1, b2 + c * x2
                            if real_j:
                                viscous_heat[j] += 0.5 * c * approach
                    if real_j:
                        force[j, 0] -= b0
                        force[j, 1] -= b1
                        force[j, 2] -= b2
                force[i, 0] += f0 + q0 + p0
                force[i, 1] += f1 + q1 + p1
                force[i, 2] += f2 + q2 + p2
                hourglass_force[i, 0] += q0
                hourglass_force[i, 1] += q1
                hourglass_force[i, 2] += q2
                viscous_heat[i] += heat
                if withheld:
                    withheld_force[i, 0] += w0
                    withheld_force[i, 1] += w1
                    withheld_force[i, 2] += w2


@jit
def hourglass_stiffness(volume, offsets, neighbours, hourglass_weight, n, hourglass_modulus, hourglass_coefficient,
                        out):
    """Sum of the hourglass spring stiffnesses of each real particle (for the time step)."""
    for i in range(n):
        s = 0.0
        for k in range(offsets[i], offsets[i + 1]):
            j = neighbours[k]
            s += (hourglass_coefficient * 0.5 * (hourglass_modulus[i] + hourglass_modulus[j])
                  * volume[i] * volume[j] * hourglass_weight[k])
        out[i] = s
