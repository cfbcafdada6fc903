"""Semi-analytic shock answers in uniaxial strain: Hugoniots, impedance match, release.

Written independently of the solver (it imports nothing from ``sphdmg.core`` or
``sphdmg.materials``) so that the solver can be checked against it.

Conventions
-----------
* Lagrangian (reference) description: ``X`` reference position, ``J = V / V0 = rho0 / rho``
  (uniaxial strain, so ``J = F11``), ``u`` particle velocity, wave speeds are Lagrangian
  (reference lengths per time; for a wave running into material at rest they equal the
  Eulerian ``Us``).
* Stresses are **tension positive** (``sigma`` is sigma_xx as the solver's gauges report
  it); pressure ``p`` is compression positive, ``sigma = -p + s`` with ``s`` the deviator
  s_xx (tension positive).
* ``E`` is internal energy per unit **reference** volume (J/m^3), as in LS-DYNA
  ``*EOS_GRUNEISEN``; its rate is ``dE = sigma dJ`` (the stress power ``P : dF``), which
  includes the elastic shear energy and the plastic work.

Physics
-------
EOS (``MieGruneisen``), Steinberg's form as in LS-DYNA, ``mu = 1/J - 1``::

    mu > 0:  p = rho0 C0^2 mu [1 + (1 - G0/2) mu - (b/2) mu^2]
                 / [1 - (S1 - 1) mu - S2 mu^2/(mu + 1) - S3 mu^3/(mu + 1)^2]^2  + (G0 + b mu) E
    mu <= 0: p = rho0 C0^2 mu + (G0 + b mu) E

Its cold term is the Hugoniot-referenced one: on the principal Hugoniot
(``E = p (1 - J) / 2``) the EOS gives *exactly* Steinberg's
``Us = C0 + S1 up + S2 up^2/Us + S3 up^3/Us^2`` for any ``G0``, ``b`` (checked in the tests).

Strength (``Material``): elastic-perfectly-plastic, shear modulus ``G``, yield ``Y``.
In uniaxial strain with the hypo-elastic (Jaumann) rate the solver uses,
``D_xx = dJ/J``, so ``s = s0 + (4/3) G ln(J/J0)`` while ``|s| < (2/3) Y``, then ``s = -+(2/3) Y``.
The Hugoniot elastic limit is at ``ln J = -Y/(2G)``; linearised,
``sigma_HEL = -(K + 4G/3) Y / (2G)`` with ``K = rho0 C0^2`` (the EOS's bulk modulus at the
reference state).

Jumps (``shock``): a Rayleigh line from state 0 to state 1 in the Lagrangian frame,
direction ``d = +1`` (right-going) or ``-1`` (left-going)::

    mass      u1 - u0 = d U (J0 - J1)
    momentum  sigma0 - sigma1 = rho0 U^2 (J0 - J1)
    energy    E1 - E0 = (sigma0 + sigma1)(J1 - J0) / 2

with ``sigma1 = -p(J1, E1) + s1``; ``p`` is linear in ``E`` so the energy condition is solved in
closed form for ``sigma1``. A compression from a state below yield is a two-wave structure:
an elastic shock to yield, then a plastic shock from that state (single overdriven shock if
the plastic one would be faster).

Release (``_Release``): a centred simple wave, integrated along the isentrope with the stress
power: ``dE/dJ = sigma``, ``du = -d C dJ``, ``rho0 C^2 = dsigma/dJ`` along the path; first
elastic (the deviator reverses from ``s0`` to ``+(2/3) Y`` at ``C`` near the longitudinal
speed), then plastic (bulk speed).

Interactions (``riemann``): the interface velocity where the left material's left-going wave
curve meets the right material's right-going one, ``sigma_L(u*) = sigma_R(u*)``; each curve is
a shock curve for compression and the release isentrope for expansion. Material interfaces
cannot carry tension (they open, as in the reference hydrocode).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

__all__ = [
    "MieGruneisen", "Material", "State", "MaterialState", "Wave", "Interaction",
    "AL6061_T6", "PMMA", "shock", "compression", "release", "riemann",
    "impedance_match", "transmission", "hydrodynamic_hugoniot",
    "acoustic_spall_tension", "spall_tension", "spall_plane_estimate",
    "FlyerPlateFacts", "flyer_plate_facts",
]


# --------------------------------------------------------------------------- EOS


@dataclass(frozen=True)
class MieGruneisen:
    """Mie-Grüneisen EOS in Steinberg's form (LS-DYNA ``*EOS_GRUNEISEN``), SI units.

    ``pressure(J, E)`` with ``J = rho0/rho`` and ``E`` per unit reference volume (see the
    module docstring for the formula). ``b`` is LS-DYNA's ``A``: ``Gamma = gamma0 + b mu``.
    """

    rho0: float
    c0: float
    s1: float
    s2: float = 0.0
    s3: float = 0.0
    gamma0: float = 0.0
    b: float = 0.0

    @property
    def bulk_modulus(self) -> float:
        """K = rho0 C0^2, the reference bulk modulus the EOS implies (dp/dmu at mu = 0)."""
        return self.rho0 * self.c0**2

    def gamma(self, J: float) -> float:
        """Grüneisen coefficient as it multiplies E: gamma0 + b mu."""
        return self.gamma0 + self.b * (1.0 / J - 1.0)

    def _shape(self, mu: float) -> tuple[float, float, float, float]:
        """Numerator N, denominator D of the compression branch and their mu-derivatives."""
        g0, b, s1, s2, s3 = self.gamma0, self.b, self.s1, self.s2, self.s3
        n = 1.0 + (1.0 - 0.5 * g0) * mu - 0.5 * b * mu**2
        dn = (1.0 - 0.5 * g0) - b * mu
        d = 1.0 - (s1 - 1.0) * mu - s2 * mu**2 / (mu + 1.0) - s3 * mu**3 / (mu + 1.0) ** 2
        dd = -(s1 - 1.0) - s2 * mu * (mu + 2.0) / (mu + 1.0) ** 2 - s3 * mu**2 * (mu + 3.0) / (mu + 1.0) ** 3
        return n, dn, d, dd

    def cold(self, J: float) -> float:
        """The E-independent part of p (the 'reference curve' term)."""
        mu = 1.0 / J - 1.0
        K = self.bulk_modulus
        if mu <= 0.0:
            return K * mu
        n, _, d, _ = self._shape(mu)
        return K * mu * n / d**2

    def pressure(self, J, E=0.0):
        """p(J, E), compression positive. Accepts scalars or arrays."""
        if np.ndim(J) or np.ndim(E):
            return np.vectorize(self.pressure, otypes=[float])(J, E)
        return self.cold(J) + self.gamma(J) * E

    def dp_dJ(self, J: float, E: float) -> float:
        """Partial derivative of p with respect to J at constant E (analytic)."""
        mu = 1.0 / J - 1.0
        K = self.bulk_modulus
        if mu <= 0.0:
            dp_dmu = K + self.b * E
        else:
            n, dn, d, dd = self._shape(mu)
            dp_dmu = K * (n / d**2 + mu * dn / d**2 - 2.0 * mu * n * dd / d**3) + self.b * E
        return -dp_dmu / J**2

    # -- principal (hydrodynamic) Hugoniot from rest ---------------------------------

    def hugoniot_pressure(self, J: float) -> float:
        """p_H(J) on the principal Hugoniot from (J = 1, E = 0, p = 0): the EOS evaluated at
        the Rankine-Hugoniot energy E = p (1 - J)/2, solved in closed form:
        p_H = p_cold(J) / (1 - Gamma(J) (1 - J)/2)."""
        return self.cold(J) / (1.0 - 0.5 * self.gamma(J) * (1.0 - J))

    def hugoniot_at_up(self, up: float) -> tuple[float, float, float]:
        """(p, Us, J) on the principal Hugoniot at particle velocity ``up`` > 0, from the EOS:
        p = rho0 Us up and J = 1 - up/Us (mass and momentum), p = p_H(J) (energy + EOS)."""
        if up <= 0.0:
            return 0.0, self.c0, 1.0

        def mismatch(J):
            return math.sqrt(self.hugoniot_pressure(J) * (1.0 - J) / self.rho0) - up

        J = brentq(mismatch, 1.0 - 1e-12, _lowest_J(self), xtol=1e-15, rtol=1e-15)
        p = self.hugoniot_pressure(J)
        return p, up / (1.0 - J), J

    def steinberg_us(self, up: float) -> float:
        """Us from Steinberg's fit Us = C0 + S1 up + S2 up^2/Us + S3 up^3/Us^2 (fixed point)."""
        us = self.c0 + self.s1 * up
        for _ in range(200):
            new = self.c0 + self.s1 * up + self.s2 * up**2 / us + self.s3 * up**3 / us**2
            if abs(new - us) < 1e-13 * us:
                return new
            us = new
        return us


def _lowest_J(eos: MieGruneisen) -> float:
    """A compression limit safely above the pole of the EOS (where D = 0 or Gamma(1-J)/2 = 1)."""
    J = 0.999
    while J > 0.3:
        n, _, d, _ = eos._shape(1.0 / J - 1.0)
        if d <= 0.05 or 1.0 - 0.5 * eos.gamma(J) * (1.0 - J) <= 0.05:
            break
        J -= 0.001
    return J + 0.001


def hydrodynamic_hugoniot(eos: MieGruneisen, up) -> tuple[np.ndarray, np.ndarray]:
    """Principal Hugoniot of ``eos`` at particle velocities ``up``: (p_H, Us) arrays."""
    up = np.atleast_1d(np.asarray(up, float))
    out = np.array([eos.hugoniot_at_up(float(v))[:2] for v in up])
    return out[:, 0], out[:, 1]


# --------------------------------------------------------------------------- materials, states


@dataclass(frozen=True)
class Material:
    """Elastic-perfectly-plastic + Mie-Grüneisen (the solver's ``elastic_plastic_hydro``
    without hardening). ``shear_modulus = yield_stress = 0`` is hydrodynamic; a shear modulus
    with zero yield is hydrodynamic too (the deviator is capped at 0)."""

    name: str
    eos: MieGruneisen
    shear_modulus: float = 0.0
    yield_stress: float = 0.0

    @property
    def rho0(self) -> float:
        return self.eos.rho0

    @property
    def bulk_modulus(self) -> float:
        """K = rho0 C0^2 (the one used in the linear HEL and c_L formulas)."""
        return self.eos.bulk_modulus

    @property
    def longitudinal_speed(self) -> float:
        """c_L = sqrt((K + 4G/3)/rho0), the acoustic elastic (precursor) speed."""
        return math.sqrt((self.bulk_modulus + 4.0 * self.shear_modulus / 3.0) / self.rho0)

    @property
    def bulk_speed(self) -> float:
        """c_B = C0 = sqrt(K/rho0), the acoustic plastic speed."""
        return self.eos.c0

    @property
    def has_strength(self) -> bool:
        return self.shear_modulus > 0.0 and self.yield_stress > 0.0

    @property
    def hel_strain(self) -> float:
        """ln J at the Hugoniot elastic limit, -Y/(2G) (uniaxial strain, log strain)."""
        return -self.yield_stress / (2.0 * self.shear_modulus) if self.has_strength else 0.0

    @property
    def hel_stress_linear(self) -> float:
        """sigma_HEL = -(K + 4G/3) Y/(2G), the linearised HEL (tension positive, so < 0)."""
        if not self.has_strength:
            return 0.0
        return -(self.bulk_modulus + 4.0 * self.shear_modulus / 3.0) * self.yield_stress / (2.0 * self.shear_modulus)

    def hydrodynamic(self) -> "Material":
        """The same material without strength."""
        return replace(self, name=self.name + " (hydro)", shear_modulus=0.0, yield_stress=0.0)

    def deviator(self, s0: float, J0: float, J1: float) -> float:
        """s after a monotonic path J0 -> J1 from deviator s0: s0 + (4/3) G ln(J1/J0), capped at
        +-(2/3) Y (perfect plasticity)."""
        if not self.has_strength:
            return 0.0
        cap = 2.0 * self.yield_stress / 3.0
        return min(cap, max(-cap, s0 + 4.0 * self.shear_modulus / 3.0 * math.log(J1 / J0)))

    def yield_J(self, s0: float, J0: float, sign: int) -> float:
        """J at which a compression (sign = -1) or expansion (sign = +1) from (s0, J0) reaches
        yield, s = sign (2/3) Y. Equal to J0 without strength or when already at yield."""
        if not self.has_strength:
            return J0
        target = sign * 2.0 * self.yield_stress / 3.0
        return J0 * math.exp((target - s0) * 3.0 / (4.0 * self.shear_modulus))

    def stress(self, J: float, E: float, s: float) -> float:
        """sigma_xx = -p(J, E) + s."""
        return -self.eos.pressure(J, E) + s


@dataclass(frozen=True)
class State:
    """A uniform state in uniaxial strain. sigma tension positive (Pa), u particle velocity
    (m/s), J = rho0/rho, E per reference volume (J/m^3), s deviator s_xx (Pa)."""

    sigma: float
    u: float
    J: float = 1.0
    E: float = 0.0
    s: float = 0.0

    @property
    def pressure(self) -> float:
        return self.s - self.sigma


@dataclass(frozen=True)
class MaterialState:
    """A material in a state (what ``transmission`` and ``riemann`` take)."""

    material: Material
    state: State


@dataclass(frozen=True)
class Wave:
    """One wave of a solution. ``speed`` is the Lagrangian speed (head speed for a release),
    ``tail_speed`` the release's tail speed (= speed for a shock); ``direction`` +1 right-going,
    -1 left-going; ``ahead`` is the state the wave runs into, ``behind`` the one it leaves."""

    kind: str
    direction: int
    ahead: State
    behind: State
    speed: float
    tail_speed: float

    @property
    def mean_speed(self) -> float:
        return 0.5 * (self.speed + self.tail_speed)


# --------------------------------------------------------------------------- jumps


def shock(material: Material, state0: State, J1: float, direction: int) -> tuple[State, float]:
    """The state behind a shock from ``state0`` to ``J1`` (< J0) and its Lagrangian speed.

    Energy + EOS in closed form (p linear in E), with dJ = J1 - J0 and G1 = Gamma(J1):
        sigma1 = (s1 - p_cold(J1) - G1 (E0 + sigma0 dJ/2)) / (1 + G1 dJ/2)
    then U = sqrt((sigma0 - sigma1)/(rho0 (J0 - J1))), u1 = u0 + d U (J0 - J1).
    """
    J0 = state0.J
    if J1 >= J0:
        return state0, _wave_speed(material, state0)
    eos = material.eos
    s1 = material.deviator(state0.s, J0, J1)
    dJ = J1 - J0
    g1 = eos.gamma(J1)
    sigma1 = (s1 - eos.cold(J1) - g1 * (state0.E + 0.5 * state0.sigma * dJ)) / (1.0 + 0.5 * g1 * dJ)
    E1 = state0.E + 0.5 * (state0.sigma + sigma1) * dJ
    U = math.sqrt(max(state0.sigma - sigma1, 0.0) / (material.rho0 * (J0 - J1)))
    u1 = state0.u + direction * U * (J0 - J1)
    return State(sigma1, u1, J1, E1, s1), U


def compression(material: Material, state0: State, J1: float, direction: int) -> list[Wave]:
    """Waves that compress ``state0`` to ``J1``: an elastic shock up to yield followed by a
    plastic shock (two-wave structure), or a single shock when there is nothing elastic left,
    when J1 is reached elastically, or when the plastic shock would overtake the precursor."""
    Jy = material.yield_J(state0.s, state0.J, -1)
    if J1 >= Jy or Jy >= state0.J * (1.0 - 1e-14):
        st, U = shock(material, state0, J1, direction)
        kind = "elastic shock" if (J1 >= Jy and material.has_strength) else ("plastic shock" if material.has_strength else "shock")
        return [Wave(kind, direction, state0, st, U, U)]
    hel, Ue = shock(material, state0, Jy, direction)
    st, Up = shock(material, hel, J1, direction)
    if Up >= Ue:  # overdriven: one shock from state0
        st, U = shock(material, state0, J1, direction)
        return [Wave("plastic shock", direction, state0, st, U, U)]
    return [Wave("elastic shock", direction, state0, hel, Ue, Ue),
            Wave("plastic shock", direction, hel, st, Up, Up)]


def _isentropic_modulus(material: Material, J: float, E: float, s: float, elastic: bool) -> float:
    """dsigma/dJ along the isentrope (dE = sigma dJ): -(dp/dJ|_E + Gamma sigma) + ds/dJ."""
    sigma = material.stress(J, E, s)
    m = -(material.eos.dp_dJ(J, E) + material.eos.gamma(J) * sigma)
    if elastic:
        m += 4.0 * material.shear_modulus / (3.0 * J)
    return m


def _wave_speed(material: Material, state: State, elastic: bool | None = None) -> float:
    """Lagrangian characteristic speed C = sqrt((dsigma/dJ)/rho0) at a state; ``elastic``
    defaults to 'the deviator is inside the yield surface'."""
    if elastic is None:
        elastic = material.has_strength and abs(state.s) < 2.0 * material.yield_stress / 3.0 * (1 - 1e-9)
    return math.sqrt(max(_isentropic_modulus(material, state.J, state.E, state.s, elastic), 0.0) / material.rho0)


# --------------------------------------------------------------------------- release


class _Release:
    """Centred release (expansion) wave from ``state0`` running in ``direction``, integrated
    along the isentrope: y = (E, u) as functions of J, dE/dJ = sigma, du/dJ = -d C.
    Segment 1 elastic (s = s0 + 4G/3 ln(J/J0)) up to s = +(2/3) Y, segment 2 plastic."""

    def __init__(self, material: Material, state0: State, direction: int, J_max: float | None = None):
        self.m, self.s0, self.d = material, state0, direction
        self.J0 = state0.J
        self.J_el = material.yield_J(state0.s, state0.J, +1) if material.has_strength else state0.J
        self.J_max = J_max or max(1.12, self.J0 * 1.12, self.J_el * 1.05)
        self.segments = []  # (J_start, J_end, elastic, dense solution)
        y0 = [state0.E, state0.u]
        if self.J_el > self.J0:
            sol = self._integrate(self.J0, self.J_el, y0, True)
            self.segments.append((self.J0, self.J_el, True, sol))
            y0 = sol.sol(self.J_el)
        sol = self._integrate(max(self.J_el, self.J0), self.J_max, y0, False)
        self.segments.append((max(self.J_el, self.J0), self.J_max, False, sol))

    def _s(self, J: float, elastic: bool) -> float:
        if not self.m.has_strength:
            return 0.0
        if elastic:
            return self.m.deviator(self.s0.s, self.J0, J)
        return 2.0 * self.m.yield_stress / 3.0

    def _integrate(self, Ja, Jb, y0, elastic):
        m, d = self.m, self.d

        def rhs(J, y):
            E = y[0]
            s = self._s(J, elastic)
            C = math.sqrt(max(_isentropic_modulus(m, J, E, s, elastic), 0.0) / m.rho0)
            return [m.stress(J, E, s), -d * C]

        return solve_ivp(rhs, (Ja, Jb), y0, method="DOP853", dense_output=True, rtol=1e-11, atol=[1e-3, 1e-9])

    def state(self, J: float) -> State:
        for k, (Ja, Jb, elastic, sol) in enumerate(self.segments):
            if J <= Jb or k == len(self.segments) - 1:
                E, u = sol.sol(J)
                s = self._s(J, elastic)
                return State(self.m.stress(J, E, s), float(u), J, float(E), s)
        raise AssertionError

    def speed(self, J: float, elastic: bool | None = None) -> float:
        """Characteristic speed at J; ``elastic`` picks the side of the elastic/plastic kink
        (default: elastic below the kink)."""
        if elastic is None:
            elastic = self.m.has_strength and J < self.J_el
        st = self.state(J)
        return math.sqrt(max(_isentropic_modulus(self.m, st.J, st.E, st.s, elastic), 0.0) / self.m.rho0)

    def J_at(self, *, sigma: float | None = None, u: float | None = None) -> float:
        """J on the release where sigma (or u) takes the given value."""
        if sigma is not None:
            f = lambda J: self.state(J).sigma - sigma
        else:
            f = lambda J: self.d * (self.state(J).u - u) * -1.0  # u changes by -d C dJ
        if f(self.J_max) < 0:
            raise ValueError("release path too short; raise J_max")
        return brentq(f, self.J0, self.J_max, xtol=1e-15, rtol=1e-14)

    def waves(self, J1: float) -> list[Wave]:
        """The release from J0 to J1 as waves (elastic part, plastic part)."""
        out = []
        if self.J_el > self.J0:
            Je = min(J1, self.J_el)
            kind = "elastic release" if self.m.has_strength else "release"
            out.append(Wave(kind, self.d, self.s0, self.state(Je), self.speed(self.J0, True), self.speed(Je, True)))
            if J1 <= self.J_el:
                return out
        Jp = max(self.J_el, self.J0)
        kind = "plastic release" if self.m.has_strength else "release"
        out.append(Wave(kind, self.d, self.state(Jp), self.state(J1), self.speed(Jp, False), self.speed(J1, False)))
        return out


def release(material: Material, state0: State, direction: int, *, sigma: float | None = None,
            u: float | None = None) -> tuple[State, list[Wave]]:
    """Release ``state0`` by a ``direction``-going centred wave to the given sigma (or u)."""
    r = _Release(material, state0, direction)
    J = r.J_at(sigma=sigma, u=u)
    return r.state(J), r.waves(J)


# --------------------------------------------------------------------------- interactions


class _WaveCurve:
    """sigma(u) reachable from ``state0`` by one family of waves running in ``direction``:
    shocks (compression) on one side of u0, the release isentrope on the other."""

    def __init__(self, material: Material, state0: State, direction: int):
        self.m, self.s0, self.d = material, state0, direction
        self._rel: _Release | None = None

    @property
    def rel(self) -> _Release:
        if self._rel is None:
            self._rel = _Release(self.m, self.s0, self.d)
        return self._rel

    def solve(self, u: float) -> tuple[State, list[Wave]]:
        d, s0 = self.d, self.s0
        if d * (u - s0.u) > 0.0:  # compression
            def f(J):
                return d * (compression(self.m, s0, J, d)[-1].behind.u - u)
            Jlo = s0.J * 0.999
            while f(Jlo) < 0:
                Jlo = s0.J - 2.0 * (s0.J - Jlo)
                if Jlo < 0.4:
                    raise ValueError("impact too strong for this solver")
            J = brentq(f, Jlo, s0.J, xtol=1e-15, rtol=1e-15)
            w = compression(self.m, s0, J, d)
            return w[-1].behind, w
        if u == s0.u:
            return s0, []
        J = self.rel.J_at(u=u)
        return self.rel.state(J), self.rel.waves(J)

    def sigma(self, u: float) -> float:
        return self.solve(u)[0].sigma


@dataclass(frozen=True)
class Interaction:
    """Solution at an interface (or of two colliding states): ``left``/``right`` the states
    either side after the interaction, ``left_waves`` running left into the left material,
    ``right_waves`` running right. ``opened``: the interface would carry tension and opened."""

    left: State
    right: State
    left_waves: tuple[Wave, ...]
    right_waves: tuple[Wave, ...]
    left_material: Material
    right_material: Material
    opened: bool = False

    @property
    def u(self) -> float:
        return self.right.u

    @property
    def sigma(self) -> float:
        return self.right.sigma

    @property
    def target(self) -> MaterialState:
        """The right material in its new state (input for ``transmission``)."""
        return MaterialState(self.right_material, self.right)

    @property
    def flyer(self) -> MaterialState:
        return MaterialState(self.left_material, self.left)


def riemann(left: MaterialState, right: MaterialState, *, tension: bool = True) -> Interaction:
    """Interface velocity u* with sigma_L(u*) = sigma_R(u*) (left-going curve of the left
    material, right-going curve of the right one). ``tension=False``: a material interface that
    cannot pull; if sigma* > 0 both sides release to sigma = 0 and the interface opens."""
    L = _WaveCurve(left.material, left.state, -1)
    R = _WaveCurve(right.material, right.state, +1)
    f = lambda u: L.sigma(u) - R.sigma(u)  # increasing in u
    lo, hi = min(left.state.u, right.state.u), max(left.state.u, right.state.u)
    step = max(1.0, 0.05 * (hi - lo))
    while f(lo) > 0:
        lo -= step
        step *= 2
    step = max(1.0, 0.05 * (hi - lo))
    while f(hi) < 0:
        hi += step
        step *= 2
    u = brentq(f, lo, hi, xtol=1e-12, rtol=1e-15) if lo < hi else lo
    sl, wl = L.solve(u)
    sr, wr = R.solve(u)
    if not tension and sl.sigma > 0.0:  # the interface opens: both sides release to zero
        sl, sr = L.rel.state(L.rel.J_at(sigma=0.0)), R.rel.state(R.rel.J_at(sigma=0.0))
        wl, wr = L.rel.waves(sl.J), R.rel.waves(sr.J)
        return Interaction(sl, sr, tuple(wl), tuple(wr), left.material, right.material, opened=True)
    return Interaction(sl, sr, tuple(wl), tuple(wr), left.material, right.material)


def impedance_match(flyer: Material, target: Material, v_impact: float) -> Interaction:
    """A flyer at ``v_impact`` (moving right) hits a target at rest, both stress free.
    Returns the interaction: ``.u`` interface particle velocity, ``.sigma`` the shocked stress,
    ``.right_waves`` the target's precursor and plastic shock, ``.left_waves`` the flyer's."""
    return riemann(MaterialState(flyer, State(0.0, v_impact)), MaterialState(target, State(0.0, 0.0)), tension=False)


def transmission(target_state: MaterialState, window: Material) -> Interaction:
    """A right-going wave has left ``target_state`` behind it and reaches a window at rest:
    transmitted shock into the window, reflected release (lower window impedance: elastic then
    plastic for a target with strength) or reshock into the target. ``.sigma`` is the window
    stress, ``.left`` the target's state next to the interface."""
    return riemann(target_state, MaterialState(window, State(0.0, 0.0)), tension=False)


# --------------------------------------------------------------------------- tension, spall


def acoustic_spall_tension(sigma_shock: float, sigma_window: float, hel: float = 0.0,
                           Z_elastic: float = 1.0, Z_plastic: float = 1.0) -> float:
    """Acoustic estimate of the tension where the release from the flyer's free back face
    (sigma_2 -> 0) and the release from the window interface (sigma_2 -> sigma_w) have fully
    crossed (tension positive; sigma_2 = ``sigma_shock``, sigma_w = ``sigma_window``).

    Each release is elastic over a stress range 2|sigma_HEL| (the deviator goes from -2/3 Y to
    +2/3 Y; ``hel`` = sigma_HEL) with impedance ``Z_elastic``, then plastic with ``Z_plastic``:
    du(dsig) = min(dsig, 2|hel|)/Z_e + (dsig - min(dsig, 2|hel|))/Z_p. The flyer release leaves
    state a = (0, u2 - du(-sigma_2)), the window release state b = (sigma_w, u2 + du(sigma_w -
    sigma_2)). Where they cross the deviator is at +2/3 Y already, so the crossing waves are
    plastic: sigma_t = Z_p (u_t - u_a) = sigma_w - Z_p (u_t - u_b), i.e.
        sigma_t = (Z_p (u_b - u_a) + sigma_w) / 2.
    Without strength (hel = 0, one Z) this is superposition, sigma_t = sigma_w - sigma_2."""
    def du(dsig):
        el = min(dsig, 2.0 * abs(hel))
        return el / Z_elastic + (dsig - el) / Z_plastic

    gap = du(-sigma_shock) + du(sigma_window - sigma_shock)  # u_b - u_a
    return 0.5 * (Z_plastic * gap + sigma_window)


def spall_tension(shocked: MaterialState, sigma_window: float) -> Interaction:
    """Tension of fully crossed releases, nonlinear: the shocked state released to 0 by the
    right-going wave from the flyer's back face (state a) and to ``sigma_window`` by the
    left-going wave from the window (state b), then a and b pulled apart inside one material
    (exact elastic-plastic Riemann problem, tension allowed). ``.sigma`` is the tension
    reached without failure, on the isentropes (the acoustic estimate neglects that the
    bulk speed falls in tension)."""
    m, s2 = shocked.material, shocked.state
    a, _ = release(m, s2, +1, sigma=0.0)
    b, _ = release(m, s2, -1, sigma=sigma_window)
    return riemann(MaterialState(m, a), MaterialState(m, b), tension=True)


@dataclass(frozen=True)
class SpallEstimate:
    """Where and when the tension first reaches the strength (X from the impact face into the
    target, t from impact; nan when it never does).

    ``heads_x``, ``heads_t``: acoustic estimate, where the two elastic release heads meet
    (heads at c_L, shocks at their Lagrangian speeds). ``x``, ``t``: characteristic estimate,
    the earliest crossing of a flyer-release level and a window-release level whose exact
    Riemann state reaches the strength. ``peak_tension``: the tension of the fully crossed
    fans (``spall_tension``)."""

    heads_x: float
    heads_t: float
    x: float
    t: float
    peak_tension: float
    signal_speed: float  # speed at which the spall signal runs on to the window (c_L)


def spall_plane_estimate(material: Material, window: Material, v_impact: float,
                         flyer_length: float, target_length: float, strength: float,
                         levels: int = 40) -> SpallEstimate:
    """Spall plane of a symmetric flyer-plate impact (flyer and target of ``material``) with a
    window behind the target; ``strength`` is the tensile cutoff (Pa).

    Assumptions:
    * The plastic shocks run at their Lagrangian speeds U_p (flyer and target) from the HEL
      state; the precursors' reflections are ignored. The flyer's release is a centred fan from
      its back face at t_f = L_f/U_p,f, the window's from the target's back face at
      t_w = L_t/U_p,t (it releases sigma_2 to the window stress of ``transmission``).
    * Acoustic heads: both heads run at the reference c_L = sqrt((K + 4G/3)/rho0):
      -L_f + c_L (t - t_f) = L_t - c_L (t - t_w).
    * Characteristics: each level of a fan (a state on its release isentrope, elastic then
      plastic) runs on a straight line at its simple-wave speed C from the fan's origin (the
      bending of the characteristics in the interaction region is neglected). Where a flyer
      level a_i meets a window level b_j, the state is the exact Riemann solution of (a_i, b_j)
      in the target material (tension allowed): this is exact for the states, approximate for
      the place. The estimate is the earliest crossing with tension >= ``strength`` inside the
      target (0 < X < L_t; the flyer/target interface cannot carry tension).
    """
    flyer = target = material
    imp = impedance_match(flyer, target, v_impact)
    win = transmission(imp.target, window)
    rf = _Release(flyer, imp.left, +1)
    rw = _Release(target, imp.right, -1)
    t_f = flyer_length / imp.left_waves[-1].speed
    t_w = target_length / imp.right_waves[-1].speed

    c = target.longitudinal_speed
    cf = flyer.longitudinal_speed
    heads_t = (target_length + flyer_length + cf * t_f + c * t_w) / (cf + c)
    heads_x = -flyer_length + cf * (heads_t - t_f)

    def fan(r: _Release, J_end: float) -> list[tuple[State, float]]:
        out = []
        if r.J_el > r.J0:
            out += [(r.state(J), r.speed(J, True)) for J in np.linspace(r.J0, min(r.J_el, J_end), levels)]
        if J_end > r.J_el:
            Js = np.linspace(max(r.J_el, r.J0), J_end, levels)
            out += [(r.state(J), r.speed(J, False)) for J in Js[1 if r.J_el > r.J0 else 0:]]
        return out

    A = fan(rf, rf.J_at(sigma=0.0))
    B = fan(rw, rw.J_at(sigma=win.sigma))

    def tension(i: int, j: int) -> float:
        return riemann(MaterialState(flyer, A[i][0]), MaterialState(target, B[j][0])).sigma

    peak = tension(len(A) - 1, len(B) - 1)
    x_hit, t_hit = math.nan, math.inf
    for i in range(len(A)):
        if tension(i, len(B) - 1) < strength:
            continue
        lo, hi = -1, len(B) - 1  # tension rises with j: first j that reaches the strength
        while hi - lo > 1:
            mid = (lo + hi) // 2
            lo, hi = (lo, mid) if tension(i, mid) >= strength else (mid, hi)
        ci, cj = A[i][1], B[hi][1]
        t = (target_length + flyer_length + ci * t_f + cj * t_w) / (ci + cj)
        x = -flyer_length + ci * (t - t_f)
        if 0.0 < x < target_length and t < t_hit:
            x_hit, t_hit = x, t
    return SpallEstimate(heads_x, heads_t, x_hit, t_hit if math.isfinite(t_hit) else math.nan, peak, c)


# --------------------------------------------------------------------------- the paper's flyer plate

#: Al 6061-T6, docs/architecture.md §8.3 (Steinberg EOS; G0, Y0 of Steinberg-Guinan).
AL6061_T6 = Material("Al 6061-T6", MieGruneisen(2703.0, 5240.0, 1.40, 0.0, 0.0, 1.97, 0.48), 27.6e9, 0.29e9)
#: PMMA, Steinberg's "Lucite" fit, G 2.3 GPa, Y0 = 0 (hydrodynamic).
PMMA = Material("PMMA (Steinberg)", MieGruneisen(1182.0, 2180.0, 2.088, -1.124, 0.0, 0.85, 0.0), 2.3e9, 0.0)


@dataclass(frozen=True)
class FlyerPlateFacts:
    """Numbers for the paper's stack; stresses in Pa (tension positive), times in s from
    impact, lengths in m, speeds Lagrangian in m/s. ``details`` holds the interactions."""

    up_hydro: float             # interface particle velocity, no strength
    sigma_target_hydro: float   # shocked stress in the target, no strength
    window_hydro: float         # PMMA stress, no strength anywhere
    up: float                   # interface particle velocity, with strength
    sigma_target: float         # stress behind the target's plastic shock
    window: float               # PMMA stress: plain match (two-wave target, elastic-plastic release, one shock in PMMA)
    window_plateau: float       # PMMA stress after the wave sequence (PMMA shocked in steps)
    hel_linear: float           # -(K + 4G/3) Y/(2G)
    hel: float                  # the elastic shock to yield with the nonlinear EOS
    c_longitudinal: float       # sqrt((K + 4G/3)/rho0)
    precursor_speed: float      # Lagrangian speed of the elastic shock
    plastic_shock_speed: float  # Lagrangian speed of the plastic shock from the HEL state
    window_precursor: float     # precursor transmitted into the PMMA
    window_reload: float        # PMMA level after the elastic reload
    window_first_level: float   # PMMA level after the (modified) plastic shock
    t_precursor: float          # arrival at the gauge
    t_reload: float
    t_plastic: float
    tension_acoustic: float     # mid-plane tension, acoustic
    tension: float              # mid-plane tension, isentropes + exact Riemann
    spall: SpallEstimate
    t_spall_signal: float       # spall signal at the gauge (characteristic estimate + c_L)
    details: dict = field(default_factory=dict, repr=False)

    def table(self) -> str:
        """The facts beside the numbers of docs/architecture.md §8.2."""
        g, us, mm = 1e-9, 1e6, 1e3
        rows = [
            ("interface velocity, hydro / strength [m/s]", f"{self.up_hydro:.3f} / {self.up:.3f}", None, None),
            ("target shock stress, hydro [GPa]", self.sigma_target_hydro * g, None, None),
            ("target shock stress, strength [GPa]", self.sigma_target * g, None, None),
            ("PMMA stress, hydrodynamic [GPa]", self.window_hydro * g, -0.788, None),
            ("PMMA stress, elastic-plastic match [GPa]", self.window * g, -0.768, None),
            ("PMMA plateau after wave sequence [GPa]", self.window_plateau * g, -0.768, None),
            ("HEL, linear formula [GPa]", self.hel_linear * g, None, None),
            ("HEL, nonlinear EOS [GPa]", self.hel * g, None, None),
            ("c_L / precursor / plastic shock [m/s]",
             f"{self.c_longitudinal:.1f} / {self.precursor_speed:.1f} / {self.plastic_shock_speed:.1f}", None, None),
            ("precursor in PMMA [GPa]", self.window_precursor * g, -0.159, None),
            ("elastic reload level in PMMA [GPa]", self.window_reload * g, None, None),
            ("first level after plastic shock [GPa]", self.window_first_level * g, -0.757, None),
            ("precursor at gauge [us]", self.t_precursor * us, 1.62, None),
            ("elastic reload at gauge [us]", self.t_reload * us, None, None),
            ("plastic shock at gauge [us]", self.t_plastic * us, 1.87, None),
            ("mid-plane tension, acoustic [GPa]", self.tension_acoustic * g, 1.4, None),
            ("mid-plane tension, isentropes [GPa]", self.tension * g, 1.4, None),
            ("spall, acoustic heads meet [mm]", self.spall.heads_x * mm, 5.4, None),
            ("spall, acoustic heads meet [us]", self.spall.heads_t * us, None, None),
            ("spall, characteristics [mm]", self.spall.x * mm, 4.75, None),
            ("spall, characteristics [us]", self.spall.t * us, 2.78, None),
            ("spall signal at gauge [us]", self.t_spall_signal * us, 3.65, None),
        ]
        out = []
        for name, v, ref, _ in rows:
            val = v if isinstance(v, str) else f"{v:9.4f}"
            r = "" if ref is None or isinstance(v, str) else f"{ref:9.3f}  ({(v - ref) / abs(ref) * 100:+.2f} %)"
            out.append(f"{name:44s} {val:>9s}  {r}")
        return "\n".join(out)


def flyer_plate_facts(v_impact: float = 304.0, flyer_length: float = 5e-3, target_length: float = 10e-3,
                      gauge_depth: float = 0.15e-3, spall_strength: float = 1.2e9,
                      metal: Material = AL6061_T6, window: Material = PMMA) -> FlyerPlateFacts:
    """The paper's flyer plate: Al 6061-T6 5 mm at 304 m/s -> 10 mm Al 6061-T6 -> PMMA, gauge
    ``gauge_depth`` (reference length) into the PMMA.

    Wave sequence for the gauge:
    1. the elastic precursor (shock to the HEL, speed U_e) reaches the window at
       t1 = L_t/U_e, transmits sigma_w1 and reflects an elastic release into the target;
    2. the plastic shock (U_p, from the HEL state) meets that release at X_m, t_m
       (U_p t_m = L_t - C_r (t_m - t1), C_r the release's mean speed); the collision of the
       plastic-shocked state with the released one sends an elastic reload and a new plastic
       shock on to the window (and an elastic release back);
    3. each reaches the window at t_m + (L_t - X_m)/U and shocks the PMMA again; its
       Lagrangian speed in the (already shocked) PMMA gives the arrival at the gauge.
    Plateau: the plain match (``window``) releases the target's plastic state into a PMMA
    shocked once from rest; ``window_plateau`` uses the PMMA as the sequence left it (three
    shocks: closer to its isentrope), with the target side on the same release isentrope
    (the material left of X_m was released from sigma_2 elastically, so its isentrope is
    sigma_2's). The small reverberation in the layer X_m..L_t that gets there is not tracked.
    """
    hydro = metal.hydrodynamic()
    imp_h = impedance_match(hydro, hydro, v_impact)
    win_h = transmission(imp_h.target, window)

    imp = impedance_match(metal, metal, v_impact)
    win = transmission(imp.target, window)
    pre, pla = imp.right_waves[0], imp.right_waves[-1]
    hel_state = pre.behind

    # 1. the precursor reaches the window
    w1 = transmission(MaterialState(metal, hel_state), window)
    t1 = target_length / pre.speed
    t_pre = t1 + gauge_depth / w1.right_waves[0].speed
    # 2. its reflected release meets the plastic shock
    c_back = w1.left_waves[0].mean_speed
    t_m = (target_length + c_back * t1) / (pla.speed + c_back)
    x_m = pla.speed * t_m
    col = riemann(MaterialState(metal, pla.behind), MaterialState(metal, w1.left), tension=True)
    # 3. what the collision sends on reaches the window and reshocks the PMMA
    levels, times, state_w = [], [], w1.right
    for wv in col.right_waves:
        hit = riemann(MaterialState(metal, wv.behind), MaterialState(window, state_w), tension=False)
        t_win = t_m + (target_length - x_m) / wv.speed
        times.append(t_win + gauge_depth / hit.right_waves[0].speed)
        levels.append(hit.sigma)
        state_w = hit.right
    plateau = riemann(MaterialState(metal, col.left), MaterialState(window, state_w), tension=False)

    # mid-plane tension and spall
    rel_el, rel_pl = win.left_waves[0], win.left_waves[-1]
    tens_ac = acoustic_spall_tension(imp.sigma, win.sigma, hel_state.sigma,
                                     metal.rho0 * rel_el.mean_speed, metal.rho0 * rel_pl.mean_speed)
    tens = spall_tension(imp.target, win.sigma)
    spall = spall_plane_estimate(metal, window, v_impact, flyer_length, target_length, spall_strength)
    # the spall signal (recompression) runs elastically to the window, then into released PMMA
    released_pmma = riemann(MaterialState(metal, tens.left), MaterialState(window, win.right), tension=False)
    c_pmma = _wave_speed(window, released_pmma.right)
    t_sig = spall.t + (target_length - spall.x) / spall.signal_speed + gauge_depth / c_pmma

    return FlyerPlateFacts(
        up_hydro=imp_h.u, sigma_target_hydro=imp_h.sigma, window_hydro=win_h.sigma,
        up=imp.u, sigma_target=imp.sigma, window=win.sigma, window_plateau=plateau.sigma,
        hel_linear=metal.hel_stress_linear, hel=hel_state.sigma, c_longitudinal=metal.longitudinal_speed,
        precursor_speed=pre.speed, plastic_shock_speed=pla.speed,
        window_precursor=w1.sigma, window_reload=levels[0] if len(levels) > 1 else math.nan,
        window_first_level=levels[-1],
        t_precursor=t_pre, t_reload=times[0] if len(times) > 1 else math.nan, t_plastic=times[-1],
        tension_acoustic=tens_ac, tension=tens.sigma, spall=spall, t_spall_signal=t_sig,
        details=dict(impact=imp, window=win, impact_hydro=imp_h, window_hydro=win_h, precursor=w1,
                     collision=col, t_collision=t_m, x_collision=x_m, plateau=plateau, tension=tens),
    )


if __name__ == "__main__":
    print(flyer_plate_facts().table())


def from_deck(material) -> Material:
    """The analysis' view of a deck's ``elastic_plastic_hydro`` material (its own EOS
    parameters), so a test compares the solver with the answer for the deck it ran."""
    eos = material.eos
    return Material(material.model, MieGruneisen(material.density, eos.c0, eos.s1, eos.s2, eos.s3, eos.gamma0, eos.b),
                    material.shear_modulus, material.yield_stress)
