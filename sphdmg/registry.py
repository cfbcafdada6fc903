"""The plugin registry: built-in and third-party damage laws and material models, by name.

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
import re
from dataclasses import dataclass, field
from importlib.metadata import entry_points

import pluggy
from pydantic import BaseModel, WithJsonSchema

from . import hookspecs
from .deck.models import BY_MODE, annotated_metadata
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

    def load_entry_points(self, distribution: str | None = None) -> "Registry":
        """Load every plugin of the entry-point group (or only those of one distribution)."""
        for ep in entry_points(group=PROJECT):
            dist = (ep.dist.name, ep.dist.version) if ep.dist else ("?", "?")
            if distribution is not None and dist[0] != distribution:
                continue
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
        self.materials.cache_clear()

    def remove(self, name: str):
        self.manager.unregister(name=name)
        self._sources.pop(name, None)
        self.broken.pop(name, None)
        self.laws.cache_clear()
        self.materials.cache_clear()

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

    @functools.lru_cache(maxsize=None)
    def materials(self) -> dict:
        """name -> MaterialModel: the built-in models (sphdmg.materials), then those
        the plugins register, in the order they register them."""
        from .materials import builtin_models

        found = {model.name: model for model in builtin_models()}
        owner = dict.fromkeys(found, "sphdmg.materials")
        for impl in self.manager.hook.register_materials.get_hookimpls():
            dist, version = self._sources.get(impl.plugin_name, (IN_PROCESS, ""))
            collected = []
            try:
                impl.function(register=collected.append)
            except Exception as exc:
                self.broken[impl.plugin_name] = f"{dist} {version}: {type(exc).__name__}: {exc}"
                continue
            for model in collected:
                if model.name in found:
                    raise RegistryError(f"two plugins register the material model '{model.name}': "
                                        f"'{owner[model.name]}' and plugin '{impl.plugin_name}' ({dist} {version})")
                found[model.name], owner[model.name] = model, impl.plugin_name
        return found

    def __hash__(self):
        return id(self)


def _manager() -> pluggy.PluginManager:
    pm = pluggy.PluginManager(PROJECT)
    pm.add_hookspecs(hookspecs)
    return pm


@functools.lru_cache(maxsize=1)
def builtin_registry() -> Registry:
    """The laws shipped with sphdmg only: what the checked-in schema describes."""
    return Registry().load_entry_points(distribution=PROJECT)


@functools.lru_cache(maxsize=1)
def get_registry() -> Registry:
    """The registry of this process: every installed plugin, loaded once."""
    return Registry().load_entry_points()


# ---------------------------------------------------------------- what `sphdmg plugins` shows

_QUANTITY_UNIT = re.compile(r"a number in (\S+) or a string with a unit")  # `deck.models.quantity`'s description


def parameter_lines(config: type[BaseModel]) -> list[str]:
    """The parameters of a law's config, one 'name [unit] = default: description'
    each. The unit comes from the field's own JSON schema (a `quantity` names its SI
    unit there, or a ``"unit"`` key a plugin adds); a plain number is '[-]', a choice
    lists its values."""
    tag = {"law", "rule"}
    properties = config.model_json_schema(by_alias=True).get("properties", {})
    lines = []
    for name, field in config.model_fields.items():
        key = field.alias or name
        if key in tag:
            continue
        prop = properties.get(key, {})
        metadata = [*field.metadata, *annotated_metadata(field.annotation)]
        own = next((m.json_schema for m in metadata if isinstance(m, WithJsonSchema) and m.json_schema), {})
        found = _QUANTITY_UNIT.search(own.get("description", ""))
        per_mode = " per mode" if any(meta is BY_MODE for meta in metadata) else ""
        if "unit" in prop:
            unit = f" [{prop['unit'] or '-'}]"
        elif found:
            unit = f" [{'-' if found.group(1) == 'SI' else found.group(1)}]{per_mode}"
        elif "enum" in prop:
            unit = " {" + "|".join(map(str, prop["enum"])) + "}"
        elif prop.get("type") in ("number", "integer"):
            unit = " [-]"
        else:
            unit = ""
        default = "" if field.is_required() else f" = {field.default}"
        description = prop.get("description") or own.get("description", "")
        lines.append(f"{key}{unit}{default}" + (f": {description}" if description else ""))
    return lines


def law_rows(registry: Registry) -> list[tuple[str, str, str, str, str, list[str]]]:
    """(law, hook point, plugin, distribution, version, parameter lines) for every
    registered law, by hook point then name. Raises `RegistryError` as `laws` does."""
    return [(name, kind, e.plugin, e.distribution, e.version or "-", parameter_lines(e.law.config))
            for kind in HOOKS for name, e in sorted(registry.laws(kind).items())]
