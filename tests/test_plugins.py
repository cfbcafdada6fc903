"""Damage laws as plugins (docs/architecture.md §5): the built-ins come through entry points like
any other; the example plugin (examples/custom_plugin) registered in-process and
through an entry point; two plugins claiming one name; a plugin that fails to load;
`sphdmg plugins`.

Independent of whether the example plugin is pip-installed: where it is, the tests
take it out of the process registry for their duration, and a temporary
distribution of the same name shadows it."""

import importlib
import json
import os
import shutil
import subprocess
import sys
import tomllib

import h5py
import numpy as np
import pytest

import sphdmg
from conftest import EXAMPLES
from sphdmg import cli
from sphdmg.deck.assemble import deck_model
from sphdmg.deck.load import DeckError, parse_deck
from sphdmg.registry import Registry, RegistryError, get_registry

CUSTOM = EXAMPLES / "custom_plugin"
DECK = CUSTOM / "bar_max_strain.json"
CUSTOM_PROJECT = tomllib.loads((CUSTOM / "pyproject.toml").read_text())["project"]

# law names per hook point, and the entry point (plugin) each comes from
BUILTINS = {
    "initiation": {"cochran_banner": "cochran_banner", "max_stress": "max_stress", "von_mises": "von_mises",
                   "chang_chang": "chang_chang"},
    "growth": {"cochran_banner": "cochran_banner", "immediate": "growth", "gradual": "growth"},
    "visibility": {"none": "visibility", "neighbour_shadow": "visibility"},
}
INITIATION_LIST = "'chang_chang', 'cochran_banner', 'max_stress', 'von_mises'"

TWIN = '''
from typing import Literal
import numpy as np
from sphdmg.hookspecs import Config, InitiationCriterion, hookimpl

class Twin(Config):
    law: Literal["twin"]

@hookimpl
def register_initiation_criteria(register):
    register(InitiationCriterion(name="twin", config=Twin, compile=lambda c: (None, np.zeros(1))))
'''
RAISING_HOOK = '''
from sphdmg.hookspecs import hookimpl

@hookimpl
def register_growth_laws(register):
    raise ValueError("no growth today")
'''
# modules these tests import; each test starts and ends without them
PACKAGES = ("sphdmg_max_strain", "twin_a", "twin_b", "broken_laws", "raising_hook")


@pytest.fixture(autouse=True)
def forget_test_modules():
    def ours():
        return [k for k in sys.modules if k.split(".")[0] in PACKAGES]

    saved = {k: sys.modules.pop(k) for k in ours()}
    yield
    for k in ours():
        del sys.modules[k]
    sys.modules.update(saved)


@pytest.fixture
def no_max_strain():
    """The process registry without a max_strain law (taken out if the example is installed)."""
    registry = get_registry()
    entry = registry.laws("initiation").get("max_strain")
    if entry is None:
        yield registry
        return
    plugin = registry.manager.get_plugin(entry.plugin)
    registry.remove(entry.plugin)
    try:
        yield registry
    finally:
        registry.add(plugin, entry.plugin, (entry.distribution, entry.version))


@pytest.fixture
def max_strain(no_max_strain, monkeypatch):
    """The example's module, imported from its source folder and added to the process registry."""
    monkeypatch.syspath_prepend(str(CUSTOM))
    module = importlib.import_module("sphdmg_max_strain.max_strain")
    no_max_strain.add(module, "max_strain_test")
    try:
        yield module
    finally:
        no_max_strain.remove("max_strain_test")


def _distribution(root, name, version, entry_points: dict, files: dict | None = None):
    """An installed distribution as pip leaves it, without pip: NAME-VERSION.dist-info
    with METADATA and entry_points.txt, and its modules, in `root` (on sys.path)."""
    info = root / f"{name.replace('-', '_')}-{version}.dist-info"
    info.mkdir()
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {name}\nVersion: {version}\n")
    (info / "entry_points.txt").write_text("[sphdmg]\n" + "".join(f"{k} = {v}\n" for k, v in entry_points.items()))
    for path, text in (files or {}).items():
        (root / path).write_text(text)


def _custom_distribution(root):
    """The example plugin as a distribution of its own name, which shadows an installed one."""
    shutil.copytree(CUSTOM / "sphdmg_max_strain", root / "sphdmg_max_strain",
                    ignore=shutil.ignore_patterns("__pycache__"))
    _distribution(root, CUSTOM_PROJECT["name"], CUSTOM_PROJECT["version"],
                  CUSTOM_PROJECT["entry-points"]["sphdmg"])


def _sphdmg(*args, pythonpath=None):
    env = dict(os.environ)
    if pythonpath:
        env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(pythonpath), env.get("PYTHONPATH")]))
    return subprocess.run([sys.executable, "-m", "sphdmg", *args], capture_output=True, text=True, env=env, timeout=120)


def _deck(**initiation) -> dict:
    data = json.loads(DECK.read_text())
    data["bodies"]["target"]["damage"]["initiation"].update(initiation)
    data["output"]["file"] = "unused.h5"
    return data


# ---------------------------------------------------------------- built-ins


def test_builtins_come_through_entry_points():
    registry = Registry().load_entry_points()
    for kind, laws in BUILTINS.items():
        found = registry.laws(kind)
        for name, plugin in laws.items():
            entry = found[name]
            assert (entry.distribution, entry.version, entry.plugin) == ("sphdmg", sphdmg.__version__, plugin)
            assert entry.law.config.__module__ == f"sphdmg_plugins.{plugin}"
    assert not set(registry.broken) & {p for laws in BUILTINS.values() for p in laws.values()}


# ---------------------------------------------------------------- the example plugin, in-process


def _run_watching_bonds(deck):
    """Run a deck step by step; the stretch of every bond as the damage stage saw it
    (positions do not move between that stage and the end of a step), at the step
    each bond broke, and the largest stretch of target bonds while intact."""
    from sphdmg.solver import Simulation

    sim = Simulation(deck)
    s = sim.scene
    rows = np.repeat(np.arange(s.n), np.diff(s.offsets))
    r0 = np.linalg.norm(s.X[s.neighbours] - s.X[rows], axis=1)
    target = s.body[rows] == s.body_names.index("target")
    at_break, intact_max, first_break = [], -np.inf, None
    while sim.time < deck.time.end * (1 - 1e-12):
        before = sim.state.damage >= 1.0
        sim.step(min(sim.stable_dt(), deck.time.end - sim.time))
        stretch = np.linalg.norm(sim.state.x[s.neighbours] - sim.state.x[rows], axis=1) / r0 - 1.0
        broken = sim.state.damage >= 1.0
        if (broken & ~before).any():
            at_break.append(stretch[broken & ~before])
            if first_break is None:
                first_break = 0.5 * (s.X[rows, 0] + s.X[s.neighbours, 0])[broken & ~before]
        intact_max = max(intact_max, stretch[target & ~broken].max())
    assert not (sim.state.damage[~target] > 0).any()  # the flyer has no damage laws
    return sim, np.concatenate(at_break) if at_break else np.zeros(0), intact_max, first_break


@pytest.mark.validation  # whole runs
def test_example_plugin_breaks_exactly_the_bonds_beyond_the_critical_strain(max_strain):
    critical = _deck()["bodies"]["target"]["damage"]["initiation"]["critical_strain"]
    # with an unreachable limit nothing breaks, and the impact does stretch bonds beyond the example's limit
    sim, at_break, intact_max, _ = _run_watching_bonds(parse_deck(_deck(critical_strain=1.0)))
    assert len(at_break) == 0 and not (sim.state.damage > 0).any()
    assert intact_max > 1.5 * critical

    sim, at_break, intact_max, first = _run_watching_bonds(parse_deck(_deck()))
    assert len(at_break) > 0 and (sim.state.damage >= 1.0).sum() == len(at_break)
    assert at_break.min() >= critical * (1 - 1e-9)  # every broken bond met the criterion when it broke
    assert intact_max < critical * (1 + 1e-9)  # and no intact bond ever did
    # the reflected tension first exceeds the limit mid-target (spall), where the exact solution puts it
    assert np.all(np.abs(first - 0.005) < 5e-4)


@pytest.mark.validation  # a whole run
def test_example_deck_runs_from_the_command_line(max_strain, tmp_path, capsys):
    out = tmp_path / "bar.h5"
    assert cli.main(["run", str(DECK), "-o", str(out), "--quiet"]) == 0, capsys.readouterr().err
    assert "completed" in capsys.readouterr().out
    with h5py.File(out) as f:
        assert len(f["broken_bonds"]) > 0
        assert json.loads(f.attrs["deck"])["bodies"]["target"]["damage"]["initiation"]["law"] == "max_strain"


# ---------------------------------------------------------------- through an entry point, without pip


def test_example_plugin_through_an_entry_point(tmp_path, monkeypatch):
    _custom_distribution(tmp_path)
    monkeypatch.syspath_prepend(str(tmp_path))
    registry = Registry().load_entry_points()
    entry = registry.laws("initiation")["max_strain"]
    assert (entry.plugin, entry.distribution, entry.version) == ("max_strain", "sphdmg-max-strain", "0.1.0")
    assert str(tmp_path) in sys.modules[entry.law.config.__module__].__file__  # this copy, not an installed one
    assert "cochran_banner" in registry.laws("initiation")  # beside the built-ins
    model = deck_model(registry)
    assert model.model_validate(_deck()).bodies["target"].damage.initiation.critical_strain == 0.005
    for bad in (0.0, "0.5 %", True):  # > 0, and a plain number (Real is strict)
        with pytest.raises(ValueError, match="critical_strain"):
            model.model_validate(_deck(critical_strain=bad))


# ---------------------------------------------------------------- plugins that contradict or fail


@pytest.mark.validation  # `sphdmg` in a subprocess
def test_two_plugins_with_one_law_name_is_an_error_naming_both(tmp_path, monkeypatch):
    _distribution(tmp_path, "twin-a", "1.0", {"twin_a": "twin_a"}, {"twin_a.py": TWIN})
    _distribution(tmp_path, "twin-b", "2.0", {"twin_b": "twin_b"}, {"twin_b.py": TWIN})
    monkeypatch.syspath_prepend(str(tmp_path))
    registry = Registry().load_entry_points()
    with pytest.raises(RegistryError) as err:
        registry.laws("initiation")
    message = str(err.value)
    assert "initiation law 'twin'" in message
    assert "plugin 'twin_a' (twin-a 1.0)" in message and "plugin 'twin_b' (twin-b 2.0)" in message
    # a deck, even one without damage, says so instead of half-loading the laws
    monkeypatch.setattr("sphdmg.registry.get_registry", lambda: registry)
    with pytest.raises(DeckError, match="plugins: two plugins register the initiation law 'twin'"):
        parse_deck(json.loads((EXAMPLES / "elastic_bar_impact_1d.json").read_text()))

    r = _sphdmg("plugins", pythonpath=tmp_path)
    assert r.returncode == 2, r.stdout + r.stderr
    assert "plugin 'twin_a' (twin-a 1.0)" in r.stderr and "plugin 'twin_b' (twin-b 2.0)" in r.stderr


def test_a_plugin_that_fails_is_reported_and_the_others_work(tmp_path, monkeypatch):
    _distribution(tmp_path, "broken-laws", "0.3", {"broken": "broken_laws", "raising": "raising_hook"},
                  {"broken_laws.py": 'raise RuntimeError("missing licence file")\n', "raising_hook.py": RAISING_HOOK})
    monkeypatch.syspath_prepend(str(tmp_path))
    registry = Registry().load_entry_points()
    assert registry.broken["broken"] == "broken-laws 0.3: RuntimeError: missing licence file"  # on import
    registry.laws("growth")
    assert registry.broken["raising"] == "broken-laws 0.3: ValueError: no growth today"  # in its hook
    assert set(BUILTINS["growth"]) <= set(registry.laws("growth"))

    monkeypatch.setattr("sphdmg.registry.get_registry", lambda: registry)
    builtin = _deck()
    builtin["bodies"]["target"]["damage"]["initiation"] = {"law": "cochran_banner", "spall_strength": "1 GPa"}
    assert parse_deck(builtin).bodies["target"].damage.initiation.spall_strength == 1e9
    with pytest.raises(DeckError) as err:
        parse_deck(_deck(law="max_strain_typo"))
    (line,) = [line for line in str(err.value).splitlines() if "unknown law" in line]
    assert line.startswith("  bodies.target.damage.initiation: unknown law 'max_strain_typo'; expected one of ")
    assert all(f"'{name}'" in line for name in BUILTINS["initiation"])
    assert "plugins that failed to load: " in line and "broken (broken-laws 0.3: RuntimeError" in line


# ---------------------------------------------------------------- the command line


@pytest.mark.validation  # `sphdmg plugins` in a subprocess
def test_cli_plugins_lists_laws_with_units():
    r = _sphdmg("plugins")
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    assert lines[0].split() == ["LAW", "HOOK", "PLUGIN", "DISTRIBUTION", "VERSION", "PARAMETERS"]
    (row,) = [line for line in lines if line.split()[:2] == ["cochran_banner", "initiation"]]
    assert row.split()[2:6] == ["cochran_banner", "sphdmg", sphdmg.__version__, "spall_strength"]
    assert "spall_strength [Pa]: " in row
    assert any("critical_damage [m]" in line for line in lines)
    # the unit of an optional quantity, and of one per failure mode
    assert any("characteristic_length [m] = None: " in line for line in lines)
    assert any("critical_damage_by_mode [m] per mode = None: " in line for line in lines)
    assert any(line.split()[:2] == ["neighbour_shadow", "visibility"] for line in lines)


@pytest.mark.validation  # `sphdmg plugins` in a subprocess
def test_cli_plugins_shows_an_entry_point_plugin_and_broken_ones(tmp_path):
    _custom_distribution(tmp_path)
    _distribution(tmp_path, "broken-laws", "0.3", {"broken": "broken_laws"},
                  {"broken_laws.py": 'raise RuntimeError("missing licence file")\n'})
    r = _sphdmg("plugins", pythonpath=tmp_path)
    assert r.returncode == 0, r.stderr
    (row,) = [line for line in r.stdout.splitlines() if line.startswith("max_strain ")]
    assert row.split()[1:5] == ["initiation", "max_strain", "sphdmg-max-strain", "0.1.0"]
    assert "critical_strain [-]: " in row
    assert "  broken: broken-laws 0.3: RuntimeError: missing licence file" in r.stdout.splitlines()


def test_cli_validate_without_the_plugin_names_the_field_and_the_installed_laws(no_max_strain, capsys):
    assert cli.main(["validate", str(DECK)]) == 2
    err = capsys.readouterr().err.splitlines()
    assert err[0] == f"invalid deck {DECK}:"
    assert err[1].startswith("  bodies.target.damage.initiation: unknown law 'max_strain'; expected one of ")
    assert all(f"'{name}'" in err[1] for name in BUILTINS["initiation"])


def test_cli_validate_with_the_plugin(max_strain, capsys):
    assert cli.main(["validate", str(DECK)]) == 0
    assert capsys.readouterr().out.startswith(f"{DECK}: valid. 1D, ")


def test_readme_shows_the_example_plugin_as_it_is():
    readme = (EXAMPLES.parent / "README.md").read_text()
    assert (CUSTOM / "sphdmg_max_strain" / "max_strain.py").read_text() in readme
    assert 'max_strain = "sphdmg_max_strain.max_strain"' in readme
