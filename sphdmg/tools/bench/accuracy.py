"""The accuracy case of `sphdmg bench`: error against wall time for three problems
with exact or converged answers, over four resolutions and the main options.

- ``elastic_impact``: the 1D steel bar impact; L1 error of the mid-target stress
  history against the exact step (``analysis.elastic_impact``).
- ``flyer_plate``: the paper's 1D flyer plate without damage; L1 error of the PMMA
  gauge against the converged reference history, per plateau and window.
- ``oscillating_plate``: the 2D cantilever's first-mode period against
  Euler-Bernoulli (``analysis.plate``; a converged solid sits about 1 % above it).

Every run is a normal `run()` of the example deck with overrides; its wall time is
the run's own (setup and step loop, numba's cache warm). A default is "on the
front" when no run of the same problem is both faster and more accurate, and
"within 10 %" when the best error reached in no more time is at most 10 % lower.
An option the solver stops (a guard, a collapsing time step) is reported as unstable,
with the reason, and counts as no rival: stress-testing the options is part of the case.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

def examples_dir() -> Path | None:
    """The example decks: ./examples when run from a checkout, else the source tree's."""
    for candidate in (Path.cwd() / "examples", Path(__file__).resolve().parents[3] / "examples"):
        if (candidate / "flyer_plate_1d.json").is_file():
            return candidate
    return None


@dataclass
class Point:
    problem: str
    resolution: str
    option: str  # "default" or what was changed
    error: float  # inf when the run was stopped
    wall_s: float  # until it was stopped
    stopped: str | None = None  # why the solver stopped the run, if it did

    @property
    def default(self) -> bool:
        return self.option == "default"


# option name -> deck overrides; "default" changes nothing
OPTIONS = {
    # the elastic bar's deck has h 1.2 and viscosity 0.2/0.5, the flyer plate's h 1.3 and
    # 0.25/0.5: the options bracket both
    "elastic_impact": {"default": [], "h 1.1": ["kernel.h_factor=1.1"], "h 1.3": ["kernel.h_factor=1.3"],
                       "h 1.5": ["kernel.h_factor=1.5"],
                       "hourglass 0": ["hourglass.coefficient=0"], "hourglass 50": ["hourglass.coefficient=50"],
                       "viscosity off": ["viscosity.linear=0", "viscosity.quadratic=0"],
                       "viscosity 0.1/0.25": ["viscosity.linear=0.1", "viscosity.quadratic=0.25"],
                       "viscosity 0.5/1": ["viscosity.linear=0.5", "viscosity.quadratic=1.0"]},
    "flyer_plate": {"default": [], "h 1.2": ["kernel.h_factor=1.2"], "h 1.5": ["kernel.h_factor=1.5"],
                    "hourglass 0": ["hourglass.coefficient=0"], "hourglass 50": ["hourglass.coefficient=50"],
                    "viscosity 0.5/1": ["viscosity.linear=0.5", "viscosity.quadratic=1.0"],
                    "viscosity 0.2/0.5": ["viscosity.linear=0.2", "viscosity.quadratic=0.5"],
                    "viscosity 0.1/0.25": ["viscosity.linear=0.1", "viscosity.quadratic=0.25"]},
    "oscillating_plate": {"default": [], "h 1.5": ["kernel.h_factor=1.5"], "hourglass 1": ["hourglass.coefficient=1"],
                          "hourglass 50": ["hourglass.coefficient=50"]},
}

# resolution label -> spacing overrides
RESOLUTIONS = {
    "elastic_impact": {f"{n} particles": n for n in (50, 100, 200, 400)},
    "flyer_plate": {f"{s} um": s for s in (200, 100, 50, 25)},
    "oscillating_plate": {f"H/{k}": k for k in (5, 6, 8, 10)},
}
# the resolution each example deck ships with (tests/test_bench.py checks it against the decks)
SHIPPED = {"elastic_impact": "200 particles", "flyer_plate": "50 um", "oscillating_plate": "H/10"}
# runs within this fraction of the default's wall time count as no slower: the medians
# of runs under a second still scatter by a few per cent, and a tie must not decide the front
TIME_TIE = 0.05


def _spacing_overrides(problem: str, value) -> list[str]:
    if problem == "elastic_impact":
        s = 0.01 / value
        return [f"bodies.flyer.spacing={s!r}", f"bodies.target.spacing={s!r}", "time.end=2.8 us"]
    if problem == "flyer_plate":
        s = value * 1e-6
        return [f"bodies.{b}.spacing={s!r}" for b in ("flyer", "target", "window")]
    # The clamp must be deeper than the kernel support (2.6 spacings) at every resolution:
    # the deck's 0.01 m is 2.5 spacings at H/5, and the truncated root made that run's
    # period 0.9 % off against 2.8 % with a 3-spacing clamp, a lucky point that put
    # every finer run off the error/time front. Two periods: a coarse plate's period is
    # up to a third longer than the reference.
    spacing = 0.02 / value
    clamp = max(0.01, 3 * spacing)
    return [f"bodies.plate.spacing={spacing!r}", f"bodies.plate.geometry.min.0={-clamp!r}", "time.end=0.5 s"]


def _load(problem: str, overrides: list[str]):
    from ...deck.load import apply_overrides, parse_deck, read_deck_data

    name = {"elastic_impact": "elastic_bar_impact_1d.json", "flyer_plate": "flyer_plate_1d.json",
            "oscillating_plate": "oscillating_plate_2d.json"}[problem]
    data = read_deck_data(examples_dir() / name)
    if problem == "flyer_plate":
        del data["bodies"]["target"]["damage"]  # the reference has no spall
    data = apply_overrides(data, overrides)
    data["output"]["file"] = "unused.h5"
    return parse_deck(data, name)


def _error(problem: str, deck, result) -> float:
    if problem == "elastic_impact":
        from ...analysis.elastic_impact import ElasticImpact, longitudinal_speed, relative_l1

        g = result.gauges["mid"]
        sc = result.simulation.scene
        depth = sc.X[sc.gauges[0].particle, 0]
        m = deck.materials["steel"]
        exact = ElasticImpact(m.density, longitudinal_speed(m.youngs_modulus, m.poisson_ratio, m.density),
                              deck.bodies["flyer"].velocity[0], 0.005)
        t = g["time"]
        return relative_l1(t, g["stress_xx"], exact.stress_history(t, depth), exact.stress, (0.0, exact.end(depth)))
    if problem == "flyer_plate":
        from ...analysis.reference import reference_history

        t_ref, s_ref = reference_history("no_spall")
        g = result.gauges["pmma"]
        s = np.interp(t_ref, g["time"], g["stress_xx"])
        return float(np.trapezoid(np.abs(s - s_ref), t_ref) / (0.768e9 * (t_ref[-1] - t_ref[0])))
    from ...analysis.plate import first_mode_frequency
    from ...analysis.signals import period_from_crossings

    m = deck.materials["plate"]
    v = deck.bodies["plate"].velocity
    geometry = deck.bodies["plate"].geometry
    omega = first_mode_frequency(v.length, geometry.max[1] - geometry.min[1], m.youngs_modulus, m.poisson_ratio,
                                 m.density)
    g = result.gauges["tip"]
    return abs(period_from_crossings(g["time"], g["velocity_y"], band=0.2) * omega / (2.0 * np.pi) - 1.0)


def measure(problem: str, resolution: str, option: str) -> Point:
    """One option at one resolution (`measure_resolution` with that option alone)."""
    return measure_resolution(problem, resolution, [option])[0]


def measure_resolution(problem: str, resolution: str, options=None) -> list[Point]:
    """Each option (all of the problem's by default) run once for its error and time.
    Runs shorter than a second go round again, all of them in turn, up to five times,
    and keep their median time: a few milliseconds of noise would reorder the front,
    and taken in turn a drift in the machine's load falls on every option alike
    (docs/benchmarks.md, Run time against error, round five, has what timing them one
    after another did to a verdict)."""
    from ...solver import run
    from ...solver.simulation import RunError

    decks = {option: _load(problem, _spacing_overrides(problem, RESOLUTIONS[problem][resolution])
                           + OPTIONS[problem][option]) for option in (options or OPTIONS[problem])}
    points, times = {}, {}
    for option, deck in decks.items():
        started = time.perf_counter()
        try:
            result = run(deck, write=False, progress=False)
        except RunError as stop:
            points[option] = Point(problem, resolution, option, math.inf, time.perf_counter() - started,
                                   str(stop).splitlines()[0])
            continue
        points[option] = Point(problem, resolution, option, _error(problem, deck, result), 0.0)
        times[option] = [result.summary["wall_time"]]
    short = [option for option, t in times.items() if t[0] < 1.0]
    for _ in range(4):
        for option in short:
            times[option].append(run(decks[option], write=False, progress=False).summary["wall_time"])
    for option, t in times.items():
        points[option].wall_s = float(np.median(t))
    return list(points.values())


def front_check(points: list[Point]) -> dict[str, dict]:
    """Per default point: whether it is on the error/time Pareto front of its problem,
    and how much lower the best error reached in no more wall time is."""
    out = {}
    for d in (p for p in points if p.default):
        rivals = [p for p in points if p.problem == d.problem and p.wall_s <= d.wall_s * (1 + TIME_TIE)]
        best = min(p.error for p in rivals)
        on_front = not any(p.error < d.error for p in rivals)
        here = min(p.error for p in points if p.problem == d.problem and p.resolution == d.resolution)
        out[f"{d.problem} {d.resolution}"] = {
            "on_front": on_front, "best_error_in_time": best, "excess": d.error / best - 1.0 if best > 0 else 0.0,
            # errors that are not monotone in resolution make the global front a matter of luck: also say
            # how the default ranks among the options at its own resolution
            "best_error_here": here, "excess_here": d.error / here - 1.0 if here > 0 else 0.0,
            "shipped": SHIPPED.get(d.problem) == d.resolution}
    return out


def plot(points: list[Point], path: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    problems = list(dict.fromkeys(p.problem for p in points))
    fig, axes = plt.subplots(1, len(problems), figsize=(5 * len(problems), 4), squeeze=False)
    for ax, problem in zip(axes[0], problems):
        mine = [p for p in points if p.problem == problem]
        for option in dict.fromkeys(p.option for p in mine):
            pts = sorted((p for p in mine if p.option == option and p.stopped is None), key=lambda p: p.wall_s)
            style = dict(marker="o", lw=2.5, color="k", zorder=3) if option == "default" else dict(marker=".", lw=1)
            ax.loglog([p.wall_s for p in pts], [p.error for p in pts], label=option, **style)
        ax.set_title(problem)
        ax.set_xlabel("wall time (s)")
        ax.set_ylabel("error")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def run_accuracy(problems: list[str], say, output_dir: Path) -> dict | None:
    if examples_dir() is None:
        say("accuracy: needs the examples/ folder of a source checkout (run from one); skipped")
        return None
    points = []
    say(f"{'problem':<18} {'resolution':<14} {'option':<18} {'error':>9} {'wall s':>8}")
    for problem in problems:
        measure(problem, next(iter(RESOLUTIONS[problem])), "default")  # load (or compile) its kernels untimed
        for resolution in RESOLUTIONS[problem]:
            for p in measure_resolution(problem, resolution):
                points.append(p)
                error = "unstable" if p.stopped else f"{p.error:9.4f}"
                say(f"{problem:<18} {resolution:<14} {p.option:<18} {error:>9} {p.wall_s:8.2f}"
                    + (f"  stopped: {p.stopped}" if p.stopped else ""))
    checks = front_check(points)
    for key, c in checks.items():
        verdict = "on the front" if c["on_front"] else f"{100 * c['excess']:.1f} % above the front"
        shipped = " (the example's own resolution)" if c["shipped"] else ""
        say(f"  default {key}{shipped}: {verdict}; {100 * c['excess_here']:.1f} % above the best option at this resolution")
    png = plot(points, output_dir / "bench_accuracy.png")
    say(f"wrote {png}")
    # JSON has no infinity: a stopped run's error is null, its reason beside it
    return {"points": [{**p.__dict__, "error": None if p.stopped else p.error} for p in points], "defaults": checks}
