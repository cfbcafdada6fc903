"""The plugin registry: built-in and third-party damage laws, by name.

Built-in laws (package ``sphdmg_plugins``, folder ``plugins/``) are found through
the same entry-point group, ``sphdmg``, that a third-party package declares:

    [project.entry-points.sphdmg]
    my_laws = "my_package.laws"

A plugin that fails to import or to register is remembered as broken and
reported by name when a deck asks for one of its laws; decks that do not use it
run. Two plugins registering one law name is an error naming both.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field
from importlib.metadata import entry_points

import pluggy

from . import hookspecs
from .hookspecs import PROJECT, Law

HOOKS = {"initiation": "register_initiation_criteria", "growth": "register_growth_laws",
         "visibility": "register_visibility_rules"}
IN_PROCESS = "(registered in-process)"


class RegistryError(Exception):
    """Plugins that contradict each other (two laws with one name)."""


@dataclass
class Entry:
    law: Law
    plugin: str
    distribution: str
    version: str


@dataclass
class Registry:
    manager: pluggy.PluginManager = field(default_factory=lambda: _manager())
    broken: dict[str, str] = field(default_factory=dict)  # plugin name -> what went wrong
    _sources: dict[str, tuple[str, str]] = field(default_factory=dict)  # plugin name -> (distribution, version)

    def load_entry_points(self) -> "Registry":
        for ep in entry_points(group=PROJECT):
            dist = (ep.dist.name, ep.dist.version) if ep.dist else ("?", "?")
            try:
                self.add(ep.load(), ep.name, dist)
            except Exception as exc:  # a broken third-party plugin must not stop the others
                self.broken[ep.name] = f"{dist[0]} {dist[1]}: {type(exc).__name__}: {exc}"
        return self

    def add(self, plugin, name: str, source: tuple[str, str] = (IN_PROCESS, "")):
        """Register a plugin object or module (as a test or a script would)."""
        self.manager.register(plugin, name=name)
        self._sources[name] = source
        self.laws.cache_clear()

    def remove(self, name: str):
        self.manager.unregister(name=name)
        self._sources.pop(name, None)
        self.broken.pop(name, None)
        self.laws.cache_clear()

    @functools.lru_cache(maxsize=None)
    def laws(self, kind: str) -> dict[str, Entry]:
        """name -> Entry for one hook point ('initiation', 'growth', 'visibility')."""
        found: dict[str, Entry] = {}
        hook = getattr(self.manager.hook, HOOKS[kind])
        for impl in hook.get_hookimpls():
            dist, version = self._sources.get(impl.plugin_name, (IN_PROCESS, ""))
            collected: list[Law] = []
            try:
                impl.function(register=collected.append)
            except Exception as exc:
                self.broken[impl.plugin_name] = f"{dist} {version}: {type(exc).__name__}: {exc}"
                continue
            for law in collected:
                if law.name in found:
                    other = found[law.name]
                    raise RegistryError(
                        f"two plugins register the {kind} law '{law.name}': plugin '{other.plugin}' "
                        f"({other.distribution} {other.version}) and plugin '{impl.plugin_name}' ({dist} {version})")
                found[law.name] = Entry(law, impl.plugin_name, dist, version)
        return found

    def __hash__(self):
        return id(self)


def _manager() -> pluggy.PluginManager:
    pm = pluggy.PluginManager(PROJECT)
    pm.add_hookspecs(hookspecs)
    return pm


@functools.lru_cache(maxsize=1)
def get_registry() -> Registry:
    """The registry of this process: every installed plugin, loaded once."""
    return Registry().load_entry_points()
