"""The material table (sphdmg.materials): the built-in models behind one interface, a
plugin model through the `register_materials` hook, the deformation pass's dispatch
generated from the table (core.kinematics.deformation_pass), the columns of
material_state and the one Voigt order (sphdmg.voigt)."""

from typing import Literal, get_args

import numpy as np
import pytest

from conftest import deck_from, example
from sphdmg import voigt
from sphdmg.core import kinematics
from sphdmg.core.damage import _rotate_voigt
from sphdmg.core.kinematics import correction, deformation_pass
from sphdmg.deck.load import DeckError
from sphdmg.deck.models import GaugeQuantity, Model, PositiveDensity, PositivePressure, Real
from sphdmg.hookspecs import MaterialModel, hookimpl, jit
from sphdmg.materials import base, elastic, kernels, models, plastic_hydro
from sphdmg.materials.elastic import isotropic_stiffness, svk_stress
from sphdmg.registry import Registry, RegistryError, get_registry
from sphdmg.setup.scene import build_scene

BUILTIN = ["linear_elastic", "orthotropic_elastic", "elastic_plastic_hydro"]


def test_the_table_holds_the_built_in_models_in_the_order_decks_list_them():
    table = models()
    assert list(table)[: len(BUILTIN)] == BUILTIN
    for name, model in table.items():
        assert get_args(model.config.model_fields["model"].annotation) == (name,)
    # one kernel for both elastic models; the ids older code compares with
    assert kernels(table)[:2] == (elastic.stress, plastic_hydro.stress)
    assert (kinematics.MODEL_ELASTIC, kinematics.MODEL_PLASTIC_HYDRO) == (0, 1)
    assert [m.rate_form for m in table.values()][:3] == [False, False, True]
    assert [m.needs_axes for m in table.values()][:3] == [False, True, False]


def test_a_scene_takes_its_per_material_arrays_from_the_table():
    d = example("flyer_plate_1d.json")
    d["materials"]["soft"] = {"model": "linear_elastic", "density": 1000, "youngs_modulus": "1 GPa", "poisson_ratio": 0.3}
    d["bodies"]["target"]["material"] = "soft"
    deck = deck_from(d)
    s = build_scene(deck)
    names = list(deck.materials)
    k = names.index("soft")
    assert s.stress_kernels == kernels(models())
    assert [s.stress_kernels[i] for i in s.model] == [models()[deck.materials[n].model].kernel for n in names]
    assert list(s.rate_form) == [models()[deck.materials[n].model].rate_form for n in names]
    assert np.array_equal(s.stiffness[k], isotropic_stiffness(1e9, 0.3))
    assert not s.params[k].any()
    for n in names:
        if n != "soft":
            assert np.array_equal(s.params[names.index(n)], plastic_hydro.pack(deck.materials[n]))


@pytest.mark.parametrize("count", [1, 2, 3])
def test_the_dispatch_has_one_branch_per_kernel(count):
    source = kinematics._source(tuple(range(count)), importable=False)
    compile(source, "deformation", "exec")
    for k in range(1, count):
        assert f"if model[mat] == {k}:" in source or f"elif model[mat] == {k}:" in source
    assert [source.count(f"stress_{k}(i, mat,") for k in range(count)] == [1] * count
    assert ("else:\n" in source.split("mat = material[i]")[1].split("matmul3(P")[0]) == (count > 1)


# ---------------------------------------------------------------- a plugin model


class ScaledElastic(Model):
    """Isotropic St Venant-Kirchhoff with every stress times `factor` (a test model)."""

    model: Literal["scaled_elastic"]
    density: PositiveDensity
    youngs_modulus: PositivePressure
    poisson_ratio: Real
    factor: Real


@jit(inline=True)
def scaled_stress(i, mat, F, Fdot, dt, axes, stiffness, params, deviator, state, sigma, sound_speed, stored_energy, P,
                  work):
    stored_energy[i] = params[mat, 0] * svk_stress(F, axes[i], stiffness[mat], P, sigma[i], work)
    for a in range(3):
        for b in range(3):
            sigma[i, a, b] *= params[mat, 0]
            P[a, b] *= params[mat, 0]


SCALED = MaterialModel("scaled_elastic", ScaledElastic, scaled_stress,
                       stiffness=lambda m: isotropic_stiffness(m.youngs_modulus, m.poisson_ratio),
                       hourglass_modulus=lambda m: m.youngs_modulus, parameters=lambda m: np.array([m.factor]))


class ScaledPlugin:
    @hookimpl
    def register_materials(self, register):
        register(SCALED)


@pytest.fixture
def scaled_plugin():
    registry = get_registry()
    registry.add(ScaledPlugin(), "test_scaled_elastic")
    yield registry
    registry.remove("test_scaled_elastic")


def _bar(material: dict):
    d = example("elastic_bar_impact_1d.json")
    d["materials"] = {"m": material}
    for body in d["bodies"].values():
        body["material"] = "m"
    return deck_from(d, **{"bodies.flyer.spacing": 1e-3, "bodies.target.spacing": 1e-3})


def _stress(scene, kernel):
    """sigma and the stored energy of the bar stretched by 1 %, through `kernel`."""
    s = scene
    n, nt = s.n, s.n_total
    damage = np.zeros(s.n_bonds)
    Linv, supported = np.zeros((n, 3, 3)), np.zeros(n, bool)
    correction(s.X, s.volume, s.offsets, s.neighbours, damage, s.weighs_damage, s.gradient_weight, s.dim, n, Linv,
               supported, np.ones(n, bool))
    x = s.X * 1.01
    sigma, energy = np.zeros((nt, 3, 3)), np.zeros(n)
    kernel(x, np.zeros((nt, 3)), s.X, s.volume, s.offsets, s.neighbours, damage, s.weighs_damage, s.gradient_weight,
           s.dim, n, 0.0,
           Linv, supported, s.material, s.model, s.stiffness, s.params, s.axes, np.zeros(n, bool),
           np.zeros((n, 3, 3)), np.zeros(n), np.zeros((n, 3, 3)), sigma, np.zeros((n, 3, 3)),
           np.zeros((n, base.N_STATE)), energy, s.wave_speed.copy(), False, np.zeros(0, np.int64))
    return sigma[:n], energy


@pytest.mark.validation  # compiles the deformation pass for a table of three kernels
def test_a_plugin_model_is_one_registration_away(scaled_plugin):
    with pytest.raises(DeckError, match="'elastic_plastic_hydro', 'scaled_elastic'"):  # the deck knows it
        _bar({"model": "rubber", "density": 1000})
    material = {"model": "scaled_elastic", "density": 1000, "youngs_modulus": "1 GPa", "poisson_ratio": 0.3}
    scaled = build_scene(_bar({**material, "factor": 2.0}))
    plain = build_scene(_bar({**material, "model": "linear_elastic"}))
    assert scaled.stress_kernels[-1] is scaled_stress and scaled.model[0] == len(scaled.stress_kernels) - 1
    assert np.array_equal(scaled.params, [[2.0]])
    sigma, energy = _stress(scaled, deformation_pass(scaled.stress_kernels))
    sigma0, energy0 = _stress(plain, deformation_pass(plain.stress_kernels))
    assert np.abs(sigma0).max() > 0
    assert np.array_equal(sigma, 2.0 * sigma0) and np.array_equal(energy, 2.0 * energy0)


def test_two_models_with_one_name_are_refused():
    class Twin:
        @hookimpl
        def register_materials(self, register):
            register(MaterialModel("linear_elastic", ScaledElastic, scaled_stress, stiffness=None,
                                   hourglass_modulus=None))

    registry = Registry()
    registry.add(Twin(), "twin")
    with pytest.raises(RegistryError, match="material model 'linear_elastic'"):
        registry.materials()


# ---------------------------------------------------------------- material_state and Voigt


def test_the_material_state_columns_are_distinct():
    columns = [base.PLASTIC_STRAIN, base.INTERNAL_ENERGY, base.PRESSURE, base.VOLUME_RATIO, base.SOUND_SPEED]
    assert sorted(columns) == list(range(base.N_STATE))


def test_one_voigt_order_everywhere():
    assert voigt.VOIGT == ((0, 0), (1, 1), (2, 2), (1, 2), (0, 2), (0, 1))
    assert (elastic.VOIGT_ROW, elastic.VOIGT_COLUMN) == (voigt.VOIGT_ROW, voigt.VOIGT_COLUMN)
    assert get_args(GaugeQuantity)[:6] == voigt.STRESS_QUANTITIES == tuple(voigt.STRESS_INDEX)
    s = np.arange(9.0).reshape(3, 3)
    s = s + s.T
    out = np.zeros(8)
    _rotate_voigt(np.eye(3), s, out, 2)
    assert np.array_equal(out[2:], [s[a, b] for a, b in voigt.VOIGT])
    # the stiffness's shear rows are the engineering shears of yz, xz, xy
    C = isotropic_stiffness(1.0, 0.25)
    F = np.eye(3)
    F[1, 2] = F[2, 1] = 1e-3
    P, sigma = np.zeros((3, 3)), np.zeros((3, 3))
    svk_stress(F, np.eye(3), C, P, sigma, np.zeros((4, 3, 3)))
    assert sigma[1, 2] != 0 and sigma[0, 2] == sigma[0, 1] == 0
