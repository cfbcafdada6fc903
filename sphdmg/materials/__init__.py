"""The material models, found by the name a deck writes in ``model``.

A model is one file: a module of this package with a ``MODELS`` tuple of
`base.MaterialModel` (its deck config, its stress kernel, how a deck material
becomes its stiffness and parameter row), or a plugin's, registered through the
``register_materials`` hook (sphdmg.hookspecs). Nothing else names a model: the
deck's material union (deck.assemble), the scene's per-material arrays
(setup.scene) and the deformation pass's dispatch (core.kinematics,
`deformation_pass`) are all built from this table.
"""

from __future__ import annotations

import functools
import importlib
import pkgutil

from .base import MaterialModel


@functools.lru_cache(maxsize=1)
def builtin_models() -> tuple[MaterialModel, ...]:
    """The MODELS of the modules of this package, in the order of their names."""
    found = []
    for info in sorted(pkgutil.iter_modules(__path__), key=lambda i: i.name):
        found += getattr(importlib.import_module(f"{__name__}.{info.name}"), "MODELS", ())
    return tuple(found)


def models(registry=None) -> dict[str, MaterialModel]:
    """name -> model: the built-in ones, then the registry's plugins' (by default
    the registry of this process). Raises `registry.RegistryError` when two
    models have one name."""
    from ..registry import get_registry

    return (registry or get_registry()).materials()


def kernels(table: dict[str, MaterialModel]) -> tuple:
    """The distinct stress kernels of a table, in its order: a material's model id
    (``Scene.model``) is the position of its model's kernel here."""
    return tuple(dict.fromkeys(model.kernel for model in table.values()))
