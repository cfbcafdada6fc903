"""Speed cases of `sphdmg bench`: throughput, damage-stage cost, start-up, LAMMPS.

Each case runs in a fresh interpreter (``python -m sphdmg.tools.bench CASE.json``) so
that its thread count is its own and its peak memory is not inflated by the
cases before it.

Cases:
- ``throughput``: a 3D elastic-plastic Al block with Cochran-Banner bonds, hit
  by an Al slab through penalty contact, at n^3 target particles; particle-steps
  and bond updates per second, the share of each stage, peak memory per particle.
- ``damage_cost``: a 3D block whose bonds are all checked by Cochran-Banner,
  once with every bond damaging, once with none, once without damage laws: the
  share of the step the damage stage takes.
- ``startup``: the 1D flyer plate end to end, with an empty numba cache (cold)
  and again with the cache it left (warm).
- ``lammps``: the throughput scene in LAMMPS smd/tlsph, when the ``lammps``
  module is installed (``pip install ".[bench]"``); otherwise reported as skipped.
- ``impacts``: the impact examples (cube on a brittle plate, ball on a cross-ply
  plate) coarsened, from their first contact through the plate's first fractures:
  particle-steps per second with contact and damage on, and each stage's share.
"""

from __future__ import annotations

import json
import os
import re
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

SPACING = 1e-4  # m; the scene is scaled by particle count, not by size

AL = {"model": "elastic_plastic_hydro", "density": 2703, "shear_modulus": "27.6 GPa", "yield_stress": "0.29 GPa",
      "hardening_modulus": 0,
      "eos": {"type": "mie_gruneisen", "c0": 5240, "s1": 1.4, "s2": 0, "s3": 0, "gamma0": 1.97, "b": 0.48}}


def _cochran_banner(spall_strength: str = "1.2 GPa", critical_damage: str = "0.007 mm") -> dict:
    return {"initiation": {"law": "cochran_banner", "spall_strength": spall_strength},
            "growth": {"law": "cochran_banner", "critical_damage": critical_damage}}


def throughput_deck(cells: int) -> dict:
    side = cells * SPACING
    slab = max(2, cells // 4) * SPACING
    return {
        "title": f"bench: {cells}^3 Al block with Cochran-Banner bonds hit by an Al slab", "dimension": 3,
        "kernel": {"h_factor": 1.3}, "time": {"end": 1.0, "cfl": 0.3},
        "viscosity": {"linear": 0.5, "quadratic": 1.0}, "materials": {"al": AL},
        "bodies": {
            "target": {"material": "al", "spacing": SPACING, "damage": _cochran_banner(),
                       "geometry": {"type": "box", "min": [0, 0, 0], "max": [side, side, side]}},
            "slab": {"material": "al", "spacing": SPACING, "velocity": [0, 0, "-300 m/s"],
                     "geometry": {"type": "box", "min": [0, 0, side + 0.5 * SPACING],
                                  "max": [side, side, side + 0.5 * SPACING + slab]}}},
        "contact": [{"bodies": ["target", "slab"]}],
        "output": {"file": "bench.h5"}}


def damage_cost_deck(cells: int, damage: str) -> dict:
    """`damage` is "all" (every bond damaging from the first step, none fails),
    "never" (laws configured, nothing initiates) or "none" (no damage laws)."""
    side = cells * SPACING
    body = {"material": "al", "spacing": SPACING,
            "velocity": {"type": "linear", "axis": 2, "from": "-20 m/s", "to": "20 m/s"},
            "geometry": {"type": "box", "min": [0, 0, 0], "max": [side, side, side]}}
    if damage != "none":
        body["damage"] = _cochran_banner("1 Pa" if damage == "all" else "100 GPa", "1 m")
    return {"title": f"bench: damage stage cost, {damage}", "dimension": 3, "kernel": {"h_factor": 1.3},
            "time": {"end": 1.0, "cfl": 0.3}, "materials": {"al": AL}, "bodies": {"block": body},
            "output": {"file": "bench.h5"}}


def lammps_script(cells: int) -> str:
    """The throughput scene for LAMMPS smd/tlsph: the same lattice, the same kernel
    support (2.6 spacings, so the same bonds), Mie-Grueneisen (*EOS_SHOCK) and linear
    plasticity, Hertz contact between the bodies, a pairwise-strain failure on the
    target's bonds (its nearest to bond damage), SI units."""
    slab = max(2, cells // 4)
    al = "*COMMON 2703 70e9 0.33 0.5 1.0 10 1 *EOS_SHOCK 5240 1.4 1.97 *STRENGTH_LINEAR_PLASTIC 0.29e9 0"
    return f"""
dimension 3
units si
boundary sm sm sm
atom_style smd
atom_modify map array
comm_modify vel yes
neigh_modify every 10 delay 0 check yes
newton off
lattice sc {SPACING}
region everything block -3 {cells + 3} -3 {cells + 3} -3 {cells + slab + 6} units lattice
create_box 2 everything
region target block -0.1 {cells - 0.9} -0.1 {cells - 0.9} -0.1 {cells - 0.9} units lattice
region slab block -0.1 {cells - 0.9} -0.1 {cells - 0.9} {cells + 0.4} {cells + slab + 0.4} units lattice
create_atoms 1 region target
create_atoms 2 region slab
group target type 1
group slab type 2
group tlsph union target slab
set group all volume {SPACING ** 3}
set group all smd/mass/density 2703
set group all diameter {2.6 * SPACING}
set group all smd/contact/radius {0.5 * SPACING}
neighbor {2.6 * SPACING} bin
velocity slab set 0 0 -300 sum no units box
pair_style hybrid/overlay smd/tlsph smd/hertz 1.0
pair_coeff 1 1 smd/tlsph {al} *FAILURE_MAX_PAIRWISE_STRAIN 0.1 *END
pair_coeff 2 2 smd/tlsph {al} *END
pair_coeff 1 1 smd/hertz 35e9
pair_coeff 2 2 smd/hertz 35e9
pair_coeff 1 2 smd/hertz 35e9
fix dtfix tlsph smd/adjust_dt 0.3
fix integration_fix tlsph smd/integrate_tlsph
compute neighbours all smd/tlsph/num/neighs
compute bonds all reduce sum c_neighbours
thermo 100000
"""


def _load_lammps():
    """The lammps module, or None. The PyPI wheel links libmpi.so.12, which the mpich
    wheel puts in the environment's lib/ where the loader does not look."""
    import ctypes
    import glob

    for library in glob.glob(os.path.join(sys.prefix, "lib", "libmpi.so.[0-9]*")):
        try:
            ctypes.CDLL(library, mode=ctypes.RTLD_GLOBAL)
        except OSError:
            pass
        break
    try:
        import lammps
    except ImportError:
        return None
    try:
        lammps.lammps(cmdargs=["-log", "none", "-screen", "none", "-nocite"]).close()
    except OSError:
        return None
    return lammps


def _time_lammps(cells: int, steps: int) -> dict:
    lmp = _load_lammps().lammps(cmdargs=["-log", "none", "-screen", "none", "-nocite"])
    lmp.commands_string(lammps_script(cells))
    lmp.command("run 3")
    particles = int(lmp.get_natoms())
    bonds = int(lmp.extract_compute("bonds", 0, 0))
    start = time.perf_counter()
    lmp.command(f"run {steps}")
    wall = time.perf_counter() - start
    lmp.close()
    return {"particles": particles, "bonds": bonds, "steps": steps, "wall_s": wall,
            "particle_steps_per_s": particles * steps / wall, "bond_updates_per_s": bonds * steps / wall,
            "peak_rss_mb": _peak_rss() / 2**20}


# ----------------------------------------------------------------- in the child


def _peak_rss() -> float:
    """Peak resident memory of this process so far, bytes (Linux reports KiB)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024.0


def _array_bytes(*objects) -> int:
    """What the solver holds in numpy arrays (state, scene, bonds); numba's and
    LLVM's own memory is a fixed cost and shows in the peak RSS instead."""
    import numpy as np

    seen, total = set(), 0
    for obj in objects:
        for value in vars(obj).values():
            values = value if isinstance(value, (list, tuple)) else [value]
            for v in values:
                if isinstance(v, np.ndarray) and id(v) not in seen:
                    seen.add(id(v))
                    total += v.nbytes
    return total


def _time_steps(deck_data: dict, steps: int) -> dict:
    from ...deck.load import parse_deck
    from ...solver import Simulation

    deck = parse_deck(deck_data)
    sim = Simulation(deck, profile=True)
    for _ in range(3):  # the first steps still compile
        sim.step(sim.stable_dt())
    sim.profile.clear()
    start = sim.clock.last_tick = time.perf_counter()
    for _ in range(steps):
        sim.step(sim.stable_dt())
    sim.clock("other")
    wall = time.perf_counter() - start
    s = sim.scene
    total = sum(sim.profile.values()) or 1.0
    return {"particles": s.n, "ghosts": s.n_total - s.n, "bonds": s.n_bonds, "steps": steps, "wall_s": wall,
            "particle_steps_per_s": s.n * steps / wall, "bond_updates_per_s": s.n_bonds * steps / wall,
            "bytes_per_particle": _array_bytes(sim.state, s, sim.contact, sim.deformation, sim.forces, *sim.damage_laws) / s.n, "peak_rss_mb": _peak_rss() / 2**20,
            "stage_share": {k: v / total for k, v in sorted(sim.profile.items(), key=lambda kv: -kv[1])},
            "damaging_bonds": int(sim.state.damaging.sum()) if sim.damage_laws else 0}


def child(spec_path: str):
    spec = json.loads(Path(spec_path).read_text())
    import numba

    numba.set_num_threads(spec["threads"])
    if spec.get("lammps_cells"):
        print(json.dumps(_time_lammps(spec["lammps_cells"], spec["steps"])))
    else:
        print(json.dumps(_time_steps(spec["deck"], spec["steps"])))


# ---------------------------------------------------------------- in the parent


def _median_of(repeat: int, *args, **kwargs) -> dict:
    """The run with the median wall time of `repeat` runs of one case, with all
    the wall times it was picked from."""
    runs = sorted((_in_child(*args, **kwargs) for _ in range(repeat)), key=lambda r: r["wall_s"])
    median = dict(runs[len(runs) // 2])
    median["wall_s_runs"] = [r["wall_s"] for r in runs]
    return median


def _in_child(deck: dict | None, threads: int, steps: int, lammps_cells: int = 0) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        spec = Path(tmp, "case.json")
        spec.write_text(json.dumps({"deck": deck, "threads": threads, "steps": steps, "lammps_cells": lammps_cells}))
        env = dict(os.environ, NUMBA_NUM_THREADS=str(max(threads, 1)), OMP_NUM_THREADS=str(max(threads, 1)))
        out = subprocess.run([sys.executable, "-m", "sphdmg.tools.bench", str(spec)], capture_output=True, text=True,
                             env=env, cwd=tmp)
    if out.returncode != 0:
        raise RuntimeError(f"benchmark case failed:\n{out.stderr[-2000:]}")
    return json.loads(out.stdout.strip().splitlines()[-1])


# the impact examples at CI size: their particles through the plate, the steps timed
# (after 3 that compile) so that the timing covers the impact and the first fractures
SPHERE_CI_SIDE = 24e-3  # the sphere example's panel as its CI test cuts it (m across)
# the stages the step is built around; any other above this share is reported
MAIN_STAGES, OTHER_STAGE_LIMIT = ("bond forces", "deformation and stress"), 0.25


def impact_deck(folder: Path, name: str, layers: int) -> dict:
    """An impact example with `layers` particles through its plate, the projectile
    half a spacing above it, as tests/test_impact_stability.py coarsens them."""
    data = json.loads((folder / name).read_text())
    data.pop("$schema", None)
    plate = data["bodies"]["plate"]
    thickness = _length(plate["geometry"]["max"][2])
    spacing = thickness / layers
    for body in data["bodies"].values():
        body["spacing"] = spacing
    if plate["geometry"]["type"] == "laminate":
        plate["geometry"]["ply_thickness"] = spacing
        plate["geometry"]["stacking"] = _stacking_of(plate["geometry"]["stacking"], layers)
    projectile = next(b for k, b in data["bodies"].items() if k != "plate")
    shape = projectile["geometry"]
    if shape["type"] == "sphere":
        shape["center"][2] = thickness + _length(shape["radius"]) + 0.5 * spacing
    else:
        height = round(_length(shape["max"][2]) - _length(shape["min"][2]), 12)  # the deck's size, not its round-off
        shape["min"][2], shape["max"][2] = thickness + 0.5 * spacing, thickness + 0.5 * spacing + height
    data["output"] = {"file": "unused.h5"}
    return data


def _symmetric_group(stacking: str) -> tuple[str, int, int]:
    """(group, plies in the group, repeats) of a symmetric stacking "[group]ks"."""
    match = re.fullmatch(r"(\[.*\])(\d*)s", stacking)
    if not match:
        raise ValueError(f"expected a symmetric stacking '[group]ks', got {stacking!r}")
    return match[1], len(match[1].strip("[]").split("/")), int(match[2] or 1)


def _stacking_of(stacking: str, plies: int) -> str:
    """The symmetric stacking `[group]ks` repeated so that it has `plies` plies, its group
    and kind kept ("[0/90]2s" at 4 plies is "[0/90]s")."""
    group, size, _ = _symmetric_group(stacking)
    if plies % (2 * size):
        raise ValueError(f"cannot make the stacking {stacking!r} {plies} plies: its group, twice, does not divide it")
    repeats = plies // (2 * size)
    return group + ("s" if repeats == 1 else f"{repeats}s")


def panel_cut_to(folder: Path, name: str, side: float, repeat: int = 1) -> dict:
    """The sphere-on-panel example with a panel `side` across, clamped in a frame two
    particles wide as the example's, as tests/test_sphere_impact.py runs it in CI.
    `repeat` > 1 refines it: the stacking's group `repeat` times as often ("[a/b]s"
    becomes "[a/b]2s"), plies and spacing as many times thinner, one particle a ply."""
    data = json.loads((folder / name).read_text())
    data.pop("$schema", None)
    panel = data["bodies"]["panel"]
    top = round(_length(panel["geometry"]["max"][2]), 12)  # the deck's size, not its round-off
    if repeat > 1:
        _, size, count = _symmetric_group(panel["geometry"]["stacking"])
        panel["geometry"]["stacking"] = _stacking_of(panel["geometry"]["stacking"], 2 * size * count * repeat)
        thinner = round(_length(panel["spacing"]) / repeat, 12)
        panel["geometry"]["ply_thickness"] = thinner
        for body in data["bodies"].values():
            body["spacing"] = thinner
        sphere = next(b for k, b in data["bodies"].items() if k != "panel")["geometry"]
        sphere["center"][2] = top + _length(sphere["radius"]) + 0.5 * thinner
    spacing = _length(panel["spacing"])
    half, clamp = side / 2, 2 * spacing
    panel["geometry"]["min"][:2], panel["geometry"]["max"][:2] = [-half, -half], [half, half]
    frames = [([-half, -half], [-half + clamp, half]), ([half - clamp, -half], [half, half]),
              ([-half + clamp, -half], [half - clamp, -half + clamp]),
              ([-half + clamp, half - clamp], [half - clamp, half])]
    for boundary, (lo, hi) in zip(data["boundaries"], frames):
        boundary["region"] = {"min": [*lo, 0.0], "max": [*hi, top]}
    data["output"] = {"file": "unused.h5"}
    return data


# the impact examples coarsened as their CI tests run them, and the steps timed
IMPACTS = {
    "cube_plate_impact.json": (lambda folder: impact_deck(folder, "cube_plate_impact.json", 3), 150),
    "ball_cross_ply_impact.json": (lambda folder: impact_deck(folder, "ball_cross_ply_impact.json", 4), 400),
    "sphere_laminate_impact.json": (lambda folder: panel_cut_to(folder, "sphere_laminate_impact.json",
                                                                SPHERE_CI_SIDE), 400),
}


def _length(value) -> float:
    from ...deck.units import to_si

    return to_si(value, "length")


def _startup(example: Path, repeat: int) -> dict:
    """Wall time of `sphdmg run` on the 1D flyer plate with an empty numba cache
    (cold) and then with the cache it left (warm); medians of `repeat` each."""
    def once(env, tmp):
        start = time.perf_counter()
        out = subprocess.run([sys.executable, "-m", "sphdmg", "run", str(example), "-o", str(Path(tmp, "f.h5")),
                              "--quiet"], capture_output=True, text=True, env=env)
        if out.returncode != 0:
            raise RuntimeError(f"flyer plate failed:\n{out.stderr[-2000:]}")
        return time.perf_counter() - start

    cold, warm = [], []
    for _ in range(repeat):
        with tempfile.TemporaryDirectory() as tmp:
            env = dict(os.environ, NUMBA_CACHE_DIR=str(Path(tmp, "numba-cache")))
            cold.append(once(env, tmp))
            warm.append(once(env, tmp))
    return {"cold_s": float(sorted(cold)[len(cold) // 2]), "warm_s": float(sorted(warm)[len(warm) // 2]),
            "cold_runs": cold, "warm_runs": warm}


def run_speed(sizes: list[int], threads: list[int], steps: int, only: set[str], say, repeat: int = 1) -> dict:
    """The speed cases named in `only`, each the median of `repeat` runs; `say` prints a line."""
    results: dict = {}

    if "throughput" in only:
        rows = []
        say(f"{'cells':>6} {'threads':>7} {'particles':>9} {'bonds':>9} {'particle-steps/s':>17} "
            f"{'bond-updates/s':>15} {'B/particle':>10} {'peak RSS':>9}  largest stages")
        for cells in sizes:
            for t in threads:
                r = _median_of(repeat, throughput_deck(cells), t, steps)
                r.update(cells=cells, threads=t)
                rows.append(r)
                top = ", ".join(f"{k} {100 * v:.0f} %" for k, v in list(r["stage_share"].items())[:3])
                say(f"{cells:>6} {t:>7} {r['particles']:>9} {r['bonds']:>9} {r['particle_steps_per_s']:>17.3e} "
                    f"{r['bond_updates_per_s']:>15.3e} {r['bytes_per_particle']:>10.0f} {r['peak_rss_mb']:>6.0f} MB  {top}")
        results["throughput"] = rows
        for cells in sizes:
            by = {r["threads"]: r["particle_steps_per_s"] for r in rows if r["cells"] == cells}
            if 1 in by and 2 in by:
                say(f"  {cells}^3: 2 threads / 1 thread = {by[2] / by[1]:.2f}")

    if "damage_cost" in only:
        cells = min(sizes + [20])
        rows = {}
        for damage in ("all", "never", "none"):
            r = _median_of(repeat, damage_cost_deck(cells, damage), threads[-1], steps)
            rows[damage] = r
            say(f"damage cost, {damage:>5} bonds damaging: {1e3 * r['wall_s'] / steps:7.2f} ms/step, damage stage "
                f"{100 * r['stage_share'].get('damage', 0.0):4.1f} % of the step")
        say(f"  without damage laws / with laws that never initiate: "
            f"{rows['never']['wall_s'] / rows['none']['wall_s']:.2f} x faster")
        results["damage_cost"] = rows

    if "startup" in only:
        from .accuracy import examples_dir

        folder = examples_dir()
        example = folder / "flyer_plate_1d.json" if folder else None
        if example is not None:
            results["startup"] = _startup(example, repeat)
            say(f"1D flyer plate end to end: cold {results['startup']['cold_s']:.1f} s, "
                f"warm {results['startup']['warm_s']:.1f} s")
        else:
            say("startup: examples/flyer_plate_1d.json not found (run from a source checkout); skipped")

    if "impacts" in only:
        from .accuracy import examples_dir

        folder = examples_dir()
        if folder is None:
            say("impacts: examples/ not found (run from a source checkout); skipped")
        else:
            rows = {}
            for name, (coarsened, impact_steps) in IMPACTS.items():
                r = _median_of(repeat, coarsened(folder), threads[-1], impact_steps)
                rows[name] = r
                shares = ", ".join(f"{k} {100 * v:.0f} %" for k, v in list(r["stage_share"].items())[:4])
                over = [k for k, v in r["stage_share"].items() if k not in MAIN_STAGES and v > OTHER_STAGE_LIMIT]
                say(f"{name} ({r['particles']} particles, {threads[-1]} threads): "
                    f"{r['particle_steps_per_s']:.3e} particle-steps/s; {shares}"
                    + (f"; above {100 * OTHER_STAGE_LIMIT:.0f} %: {', '.join(over)}" if over else ""))
            results["impacts"] = rows

    if "lammps" in only:
        results["lammps"] = None
        if _load_lammps() is None:
            say("lammps: the 'lammps' module is not installed or does not load (pip install '.[bench]'); skipped")
        else:
            rows = []
            ours = {(r["cells"], r["threads"]): r for r in results.get("throughput", [])}
            for cells in sizes:
                r = _median_of(repeat, None, 1, steps, lammps_cells=cells)
                r.update(cells=cells, threads=1)
                rows.append(r)
                mine = ours.get((cells, 1))
                ratio = f"; sphdmg / LAMMPS = {mine['particle_steps_per_s'] / r['particle_steps_per_s']:.2f}" if mine else ""
                say(f"LAMMPS smd/tlsph {cells}^3, 1 core: {r['particles']} particles, "
                    f"{r['bonds'] / r['particles']:.1f} bonds each, {r['particle_steps_per_s']:.3e} particle-steps/s"
                    + ratio)
                results["lammps"] = rows
    return results

