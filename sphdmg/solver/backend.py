"""The kernel set a run calls: chosen once, when the run is built.

Every parallel kernel is compiled in two builds (sphdmg._jit.ThreadedKernel):
serial and threaded. A Backend holds one build of each kernel the step calls,
as attributes under the kernel's name, and the thread count the run uses; the
stages call `backend.<kernel>(...)` and nothing in the step reads a module
global to decide. A scene under SERIAL_BELOW_BONDS takes the serial builds on
one thread: its run is mostly compile time, and the serial builds compile in
half of it.

Other backends plug in here (docs/architecture.md §2.7): a CUDA backend is
another set of the same kernels under the same names, and a distributed-memory
one adds the ghost exchange of its subdomains to the step's ghost stage.
"""

from __future__ import annotations

import contextlib

import numba

from .._jit import SERIAL_BELOW_BONDS, ThreadedKernel
from ..core import boundaries, contact, damage, forces, integration, kinematics

# every kernel the step calls, by the name the stages call it; the kernels generated for
# a scene's laws and materials (core.drivers, core.kinematics.deformation_pass) are built
# by the stage that calls them, with Backend.build
STEP_KERNELS = {
    "correction": kinematics.correction,
    "bond_forces": forces.bond_forces,
    "mirror_kinematics": boundaries.mirror_kinematics,
    "mirror_tensor": boundaries.mirror_tensor,
    "impose_velocity": boundaries.impose_velocity,
    "scan_pairs": contact.scan_pairs,
    "largest_move": contact.largest_move,
    "count_failed_pairs": contact.count_failed_pairs,
    "merge_failed_pairs": contact.merge_failed_pairs,
    "contact_forces": contact.contact_forces,
    "record_rest_lengths": contact.record_rest_lengths,
    "surface_positions": contact.surface_positions,
    "spread_surface_forces": contact.spread_surface_forces,
    "tension_bounds": damage.tension_bounds,
    "particle_measures": damage.particle_measures,
    "bond_areas": damage.bond_areas,
    "symmetrise": damage.symmetrise,
    "rows_with": damage.rows_with,
    "detach": damage.detach,
    "copy_upward": damage.copy_upward,
    "kick": integration.kick,
    "drift": integration.drift,
    "deposit_heat": integration.deposit_heat,
    "power": integration.power,
    "wave_dt": integration.wave_dt,
    "count_not_finite": integration.count_not_finite,
}


class Backend:
    """One build of each step kernel, and the run's thread count: 1 for the serial builds;
    for the threaded ones, `threads` or (None) numba's as it is."""

    def __init__(self, serial: bool, threads: int | None = None):
        self.serial = serial
        self.threads = 1 if serial else threads
        for name, kernel in STEP_KERNELS.items():
            setattr(self, name, self.build(kernel))

    @property
    def name(self) -> str:
        return "serial" if self.serial else "threaded"

    def build(self, kernel):
        """This backend's build of any kernel (a plain jitted one has only one)."""
        return kernel.build(self.serial) if isinstance(kernel, ThreadedKernel) else kernel

    @contextlib.contextmanager
    def threads_set(self):
        """numba's thread count is this run's inside, and what it was outside."""
        before = numba.get_num_threads()
        if self.threads is not None:
            numba.set_num_threads(max(1, min(self.threads, numba.config.NUMBA_NUM_THREADS)))
        try:
            yield numba.get_num_threads()
        finally:
            numba.set_num_threads(before)

    def __repr__(self):
        return f"Backend({self.name}, threads={self.threads})"


def backend_for(scene, threads: int | None = None, serial: bool | None = None) -> Backend:
    """Serial builds on one thread for a scene under SERIAL_BELOW_BONDS, threaded ones above;
    `serial` forces the choice (tests compare the builds)."""
    return Backend(scene.n_bonds < SERIAL_BELOW_BONDS if serial is None else serial, threads)
