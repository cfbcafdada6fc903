"""The command line: parses, calls, prints; no physics here.

Exit codes (docs/architecture.md §6.2): 0 success, 2 invalid input (the message names the field
path and what was expected, no traceback), 1 a run that failed (which step,
which particle, which quantity; the state reached is saved).
"""

from __future__ import annotations

import argparse
import os
import shlex
import sys
from pathlib import Path

from . import __version__
from .tools.bench import CASES as _BENCH_CASES, PROBLEMS as _BENCH_PROBLEMS

EXIT_OK, EXIT_FAILED, EXIT_INVALID = 0, 1, 2


class _Parser(argparse.ArgumentParser):
    def error(self, message):
        self.print_usage(sys.stderr)
        print(f"error: {message}", file=sys.stderr)
        sys.exit(EXIT_INVALID)


def _parser() -> argparse.ArgumentParser:
    p = _Parser(prog="sphdmg", description="Total-Lagrangian SPH for solids under impact, damage on bonds.")
    p.add_argument("--version", action="version", version=f"sphdmg {__version__}")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)

    r = sub.add_parser("run", help="run a deck")
    r.add_argument("deck")
    r.add_argument("-o", "--output", help="HDF5 output file (default: the deck's output.file)")
    r.add_argument("--set", action="append", default=[], metavar="PATH=VALUE",
                   help="override a deck field, e.g. --set time.end='2 us' (repeatable)")
    r.add_argument("--restart", metavar="OUT.h5", help="go on from the checkpoint (last snapshot) of an earlier run")
    r.add_argument("--restart-with-changes", action="store_true",
                   help="let --restart go on under a deck whose physics differs from the checkpoint's")
    r.add_argument("--plot", action="store_true", help="also write a PNG of the gauge histories beside the output")
    r.add_argument("--threads", type=int,
                   help="numba threads (default: all cores); scenes under 20 000 bonds run serial kernels on one")
    r.add_argument("--quiet", action="store_true", help="no progress bar")
    r.add_argument("--profile", action="store_true", help="time each stage of the step and print the shares")
    r.add_argument("--force", action="store_true",
                   help="write the result over an existing file that is not a sphdmg result, or over the deck")
    _max_particles_option(r)

    c = sub.add_parser("compare", help="run a deck in several variants: table of their outcomes and overlaid gauges")
    c.add_argument("deck")
    c.add_argument("--vary", action="append", required=True, metavar="PATH=V1,V2,...",
                   help="one axis of variants, e.g. --vary bodies.target.damage.visibility.mode=1,2,3; "
                        "several axes give every combination")
    _many_runs_options(c)

    w = sub.add_parser("sweep", help="run a deck at several resolutions: how its gauge converges")
    w.add_argument("deck")
    w.add_argument("--refine", default="1,2,4", help="factors every spacing is divided by (default: 1,2,4)")
    _many_runs_options(w)

    v = sub.add_parser("validate", help="check a deck and print what it builds")
    v.add_argument("deck")
    v.add_argument("--set", action="append", default=[], metavar="PATH=VALUE")
    _max_particles_option(v)

    s = sub.add_parser("schema", help="write the deck JSON Schema")
    s.add_argument("-o", "--output-dir", default="schemas", help="directory for deck.schema.json (default: schemas)")
    s.add_argument("--with-plugins", action="store_true",
                   help="include the laws of every installed plugin (default: the built-in laws, as checked in)")

    sub.add_parser("plugins", help="list the damage laws of the installed plugins, and plugins that failed to load")

    b = sub.add_parser("bench", help="time the solver: throughput, damage-stage cost, start-up")
    b.add_argument("--sizes", default="30", help="target cells per edge of the throughput block, e.g. 30,50,80")
    b.add_argument("--threads", default="1,2", help="thread counts to time, e.g. 1,2")
    b.add_argument("--steps", type=int, default=20, help="timed steps per case (after 3 untimed ones)")
    b.add_argument("--repeat", type=int, default=1, help="runs per speed case; the median is reported")
    b.add_argument("--only", default=",".join(_BENCH_CASES), help=f"cases to run, of {','.join(_BENCH_CASES)}")
    b.add_argument("--problems", default=",".join(_BENCH_PROBLEMS),
                   help=f"reference problems of the accuracy case, of {','.join(_BENCH_PROBLEMS)}")
    b.add_argument("-o", "--output-dir", default=".", help="where bench.json and the PNG go (default: here)")

    pl = sub.add_parser("plot", help="PNG of the gauge histories of one output file, or of several overlaid")
    pl.add_argument("h5", nargs="+", help="result files; several are overlaid, e.g. runs of one deck with --set")
    pl.add_argument("-o", "--output", help="PNG file (default: <stem>_gauges.png beside the HDF5; "
                                           "several files: <stems>_overlay.png beside the first)")
    pl.add_argument("--quantity", help="the quantities plotted, separated by commas, e.g. stress_xx,velocity_x "
                                       "(default: every quantity the gauges record, a panel each)")
    pl.add_argument("--gauge", help="only the gauge of this name")
    pl.add_argument("--labels", help="legend labels, one per file, separated by commas (default: the file names)")
    pl.add_argument("--damage", action="store_true",
                    help="damage maps of the last snapshot instead: each ply's failure modes (a laminate) or the "
                         "front and back faces, the delamination at each interface, the fragments, and the body "
                         "gauges' force and velocity (default: <stem>_damage.png beside the HDF5)")
    return p


def _many_runs_options(parser):
    """The options `compare` and `sweep` share: each runs one deck several times."""
    parser.add_argument("--set", action="append", default=[], metavar="PATH=VALUE",
                        help="override a deck field in every run (repeatable)")
    parser.add_argument("-o", "--output-dir", default=".", help="where the runs' HDF5, the table and the PNG go")
    parser.add_argument("--gauge", help="the gauge compared and plotted (default: the deck's first)")
    parser.add_argument("--quantity", help="its recorded quantity (default: the first it records)")
    parser.add_argument("--quiet", action="store_true", help="no progress bars")
    where = parser.add_mutually_exclusive_group()
    where.add_argument("--scheduler", metavar="ADDRESS",
                       help="run the variants on the Dask cluster of this scheduler, e.g. tcp://host:8786 "
                            "(default: a local cluster sized to this machine)")
    where.add_argument("--workers", type=_count, metavar="N",
                       help="workers of the local cluster (default: one per variant, at most one per core); "
                            "0 runs the variants one after another in this process")
    parser.add_argument("--threads", type=_positive_int, metavar="N",
                        help="numba threads per variant (default: the cores shared out among the workers)")
    _max_particles_option(parser)


def _count(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        value = -1
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected 0 or a positive integer, got {text!r}")
    return value


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}")
    return value


def _max_particles_option(parser):
    parser.add_argument("--max-particles", type=_positive_int, metavar="N",
                        help="refuse a deck estimated to make more particles than N (default: as many as fit in "
                             "this machine's memory)")


def _fail(message: str, code: int) -> int:
    print(message, file=sys.stderr)
    return code


def _cmd_validate(args) -> int:
    from .deck.load import load_deck

    deck = load_deck(args.deck, args.set)
    from .setup.scene import build_scene  # after the deck: a bad deck is reported without loading the solver

    scene = build_scene(deck)
    bodies = ", ".join(f"{name} ({int((scene.body[: scene.n] == b).sum())})" for b, name in enumerate(scene.body_names))
    print(f"{args.deck}: valid. {deck.dimension}D, {scene.n} particles [{bodies}], "
          f"{scene.n_total - scene.n} ghosts, {scene.n_bonds} bonds")
    from .deck.models import Laminate
    from .deck.stacking import describe

    for name, body in deck.bodies.items():
        if isinstance(body.geometry, Laminate):  # the stacking as expanded, beside the notation it was given in
            print(f"  {name}: laminate {describe(body.geometry)}")
    return EXIT_OK


def _cmd_run(args) -> int:
    from .deck.load import load_deck
    from .io.checkpoint import checkpoint_path, result_path
    from .io.output_paths import OutputPathError, check_output_path
    from .solver import RestartError, RunError, format_profile, format_summary, run

    # a restart appends to the result file it starts from, unless -o names another
    restart_output = result_path(args.restart) if args.restart else None
    deck = load_deck(args.deck, args.set, output=args.output or restart_output)
    try:
        check_output_path(deck.output.file, args.deck, args.force,
                          "--output" if args.output else "--restart" if args.restart else "output.file")
    except OutputPathError as exc:
        return _fail(f"error: {exc}", EXIT_INVALID)
    if args.restart and not (Path(args.restart).is_file() or checkpoint_path(restart_output).is_file()):
        return _fail(f"error: --restart: no such file '{args.restart}'", EXIT_INVALID)
    try:
        result = run(deck, progress=not args.quiet, restart=args.restart, profile=args.profile, threads=args.threads,
                     restart_with_changes=args.restart_with_changes)
    except RestartError as exc:
        return _fail(f"error: {exc}", EXIT_INVALID)
    except RunError as exc:
        print(f"run failed: {exc}", file=sys.stderr)
        return _fail(_going_on(args, deck.output.file), EXIT_FAILED)
    except Exception as exc:  # a bug, or memory the machine lacks: one line, the traceback on request
        if os.environ.get("SPHDMG_TRACEBACK"):
            raise
        print(f"run failed: {type(exc).__name__}: {' '.join(str(exc).split())} "
              f"(SPHDMG_TRACEBACK=1 shows where)", file=sys.stderr)
        return _fail(_going_on(args, deck.output.file), EXIT_FAILED)
    print(format_summary(result.summary))
    if result.summary["status"] == "interrupted":
        print(_going_on(args, result.output), file=sys.stderr)
    if args.profile:
        print(format_profile(result.simulation.profile, result.summary))
    print(f"output: {result.output} (+ {result.output.with_suffix('.xdmf').name})")
    if args.plot and result.gauges:
        from .io.plot import default_png, plot_gauges

        try:
            print(f"gauge plot: {plot_gauges(result.output, default_png(result.output))}")
        except Exception as exc:  # the run and its results stand; a plot that fails must not change its outcome
            print(f"warning: no gauge plot: {' '.join(str(exc).split())}", file=sys.stderr)
    return EXIT_OK if result.summary["status"] == "completed" else EXIT_FAILED


def _going_on(args, output) -> str:
    """Where a run that stopped early left its state, and the command that goes on from it."""
    from .io.checkpoint import checkpoint_path

    if not checkpoint_path(output).is_file():
        return f"the run stopped before its first checkpoint; nothing to go on from in {output}"
    command = ["sphdmg", "run", args.deck, *(f"--set={s}" for s in args.set), "--restart", str(output)]
    if args.threads:
        command.append(f"--threads={args.threads}")
    return f"the last checkpoint is beside {output}; to go on: {shlex.join(command)}"


def _cmd_compare(args) -> int:
    from .tools.compare import compare, variants_of

    rows = compare(args.deck, variants_of(args.vary), args.output_dir, overrides=args.set, gauge=args.gauge,
                   quantity=args.quantity, progress=not args.quiet, **_study_engine(args))
    return _study_code(rows)


def _cmd_sweep(args) -> int:
    from .tools.sweep import parse_refinements, sweep

    rows = sweep(args.deck, parse_refinements(args.refine), args.output_dir, overrides=args.set, gauge=args.gauge,
                 quantity=args.quantity, progress=not args.quiet, **_study_engine(args))
    return _study_code(rows)


def _study_engine(args) -> dict:
    return {"scheduler": args.scheduler, "workers": args.workers, "threads": args.threads}


def _study_code(rows: list[dict]) -> int:
    """Exit 1 unless every variant completed, saying how many did not."""
    failed = sum(r["status"] == "failed" for r in rows)
    others = sum(r["status"] not in ("completed", "failed") for r in rows)
    if failed:
        print(f"{failed} of {len(rows)} variants failed", file=sys.stderr)
    if others:
        print(f"{others} of {len(rows)} variants did not finish (interrupted)", file=sys.stderr)
    return EXIT_OK if not failed and not others else EXIT_FAILED


def _cmd_schema(args) -> int:
    from .deck.schema import write_schema

    path = write_schema(Path(args.output_dir), with_plugins=args.with_plugins)
    print(f"wrote {path}")
    return EXIT_OK


def _cmd_plugins(args) -> int:
    from .registry import RegistryError, get_registry, law_rows

    registry = get_registry()
    try:
        rows = law_rows(registry)  # before `broken`: a hook can fail as it registers
    except RegistryError as exc:
        return _fail(f"error: plugins: {exc}", EXIT_INVALID)
    head = ("LAW", "HOOK", "PLUGIN", "DISTRIBUTION", "VERSION")
    widths = [max(len(r[c]) for r in [head, *rows]) for c in range(len(head))]
    for *cells, params in [(*head, ["PARAMETERS"]), *rows]:
        for k, param in enumerate(params or ["-"]):  # one line per parameter, the other columns on the first
            print("  ".join(c.ljust(w) if k == 0 else " " * w for c, w in zip(cells, widths)) + "  " + param)
    if registry.broken:
        print("\nplugins that failed to load (decks that use their laws are invalid):")
        for name, error in registry.broken.items():
            print(f"  {name}: {error}")
    return EXIT_OK


def _cmd_plot(args) -> int:
    from .io.plot import PlotError, default_png, plot_gauges

    files = [Path(h) for h in args.h5]
    for h5 in files:
        if not h5.exists():
            return _fail(f"error: h5: no such file '{h5}'", EXIT_INVALID)
    if args.damage:
        return _plot_damage(args, files)
    labels = args.labels.split(",") if args.labels else None
    if labels is not None and len(labels) != len(files):
        return _fail(f"error: --labels: expected {len(files)} labels, one per file, got {len(labels)}", EXIT_INVALID)
    out = Path(args.output) if args.output else default_png(files)
    try:
        png = plot_gauges(files, out, quantity=args.quantity, labels=labels, gauge=args.gauge)
    except PlotError as exc:  # names the file
        return _fail(f"error: {exc}", EXIT_INVALID)
    except ValueError as exc:
        return _fail(f"error: {'--gauge' if args.gauge else '--quantity'}: {exc}", EXIT_INVALID)
    print(f"gauge plot: {png}")
    return EXIT_OK


def _plot_damage(args, files) -> int:
    from .io.damage_plot import default_damage_png, plot_damage
    from .io.plot import PlotError

    if len(files) != 1:
        return _fail(f"error: --damage: maps one result file, got {len(files)}", EXIT_INVALID)
    for option in ("quantity", "gauge", "labels"):
        if getattr(args, option):
            return _fail(f"error: --{option}: not an option of --damage, which maps the last snapshot", EXIT_INVALID)
    out = Path(args.output) if args.output else default_damage_png(files[0])
    try:
        png = plot_damage(files[0], out)
    except PlotError as exc:
        return _fail(f"error: {exc}", EXIT_INVALID)
    print(f"damage plot: {png}")
    return EXIT_OK


def _int_list(text: str, option: str) -> list[int]:
    try:
        values = [int(v) for v in text.split(",") if v.strip()]
    except ValueError:
        values = []
    if not values or min(values) < 1:
        raise ValueError(f"error: {option}: expected positive integers separated by commas, got '{text}'")
    return values


def _cmd_bench(args) -> int:
    from .tools.bench import run_bench

    try:
        sizes, threads = _int_list(args.sizes, "--sizes"), _int_list(args.threads, "--threads")
    except ValueError as exc:
        return _fail(str(exc), EXIT_INVALID)
    only = {c.strip() for c in args.only.split(",") if c.strip()}
    unknown = only - set(_BENCH_CASES)
    if unknown or not only:
        return _fail(f"error: --only: unknown case(s) {', '.join(sorted(unknown)) or '(none given)'}; "
                     f"expected some of {', '.join(_BENCH_CASES)}", EXIT_INVALID)
    if args.steps < 1 or args.repeat < 1:
        bad = "--steps" if args.steps < 1 else "--repeat"
        return _fail(f"error: {bad}: expected a positive integer, got {getattr(args, bad[2:])}", EXIT_INVALID)
    problems = tuple(p.strip() for p in args.problems.split(",") if p.strip())
    unknown = set(problems) - set(_BENCH_PROBLEMS)
    if unknown or not problems:
        return _fail(f"error: --problems: unknown problem(s) {', '.join(sorted(unknown)) or '(none given)'}; "
                     f"expected some of {', '.join(_BENCH_PROBLEMS)}", EXIT_INVALID)
    run_bench(sizes, threads, args.steps, only, Path(args.output_dir), problems, args.repeat)
    return EXIT_OK


_COMMANDS = {"run": _cmd_run, "bench": _cmd_bench, "validate": _cmd_validate, "schema": _cmd_schema, "plot": _cmd_plot,
             "plugins": _cmd_plugins, "compare": _cmd_compare, "sweep": _cmd_sweep}


EXIT_INTERRUPTED = 130  # 128 + SIGINT, as a shell reports a command Ctrl-C stopped
EXIT_BROKEN_PIPE = 141  # 128 + SIGPIPE, as a shell reports a command whose reader closed the pipe


def main(argv: list[str] | None = None) -> int:
    try:
        from .deck.limits import particle_limit
        from .deck.load import DeckError

        args = _parser().parse_args(argv)
        try:
            with particle_limit(getattr(args, "max_particles", None)):
                return _COMMANDS[args.command](args)
        except DeckError as exc:
            # found while the scene was built: name the deck, unless an option is at fault (--gauge)
            if exc.source is None and getattr(args, "deck", None) and not any(p.startswith("-") for p, _ in exc.issues):
                exc = DeckError(exc.issues, args.deck)
            return _fail(str(exc), EXIT_INVALID)
    except KeyboardInterrupt:  # a run's step loop saves its state itself; elsewhere there is nothing to save
        return _fail("interrupted", EXIT_INTERRUPTED)
    except BrokenPipeError:  # the reader went away (`sphdmg plugins | head`): say nothing more to it
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())  # so that the exit's flush cannot fail again
        return EXIT_BROKEN_PIPE

