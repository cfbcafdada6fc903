"""`sphdmg compare`: variants from --vary axes, validated before any run, a table,
the overlaid gauges, and the exact errors a user sees for a bad variation."""

import json

import h5py
import numpy as np
import pytest

from conftest import EXAMPLES
from sphdmg import cli
from sphdmg.tools.compare import gauge_distance, parse_vary, variants_of
from sphdmg.deck.load import DeckError


def test_values_are_json_where_they_parse_and_plain_strings_otherwise():
    assert parse_vary("bodies.target.damage.visibility.mode=1,2,3")[1] == [
        "bodies.target.damage.visibility.mode=1", "bodies.target.damage.visibility.mode=2",
        "bodies.target.damage.visibility.mode=3"]
    assert parse_vary("a.law=max_stress,von_mises")[1] == ["a.law=max_stress", "a.law=von_mises"]
    assert parse_vary("v=null,[0, 1]")[1] == ["v=null", "v=[0, 1]"]


def test_every_combination_of_the_axes_is_a_variant_in_order():
    v = variants_of(["a=1,2", "b=x,y"])
    assert list(v) == ["a=1; b=x", "a=1; b=y", "a=2; b=x", "a=2; b=y"]
    assert v["a=2; b=x"] == ["a=2", "b=x"]


def test_a_bad_variation_names_what_is_expected():
    with pytest.raises(DeckError) as err:
        parse_vary("mode")
    assert str(err.value) == ("invalid deck --vary:\n  mode: a variation is PATH=V1,V2,..., "
                              "e.g. bodies.target.damage.visibility.mode=1,2,3")
    with pytest.raises(DeckError) as err:
        parse_vary("a.b=1,,2")
    assert str(err.value) == "invalid deck --vary:\n  a.b: expected values separated by commas, got '1,,2'"


def test_gauge_distance_is_the_mean_gap_per_peak():
    t = np.linspace(0.0, 1.0, 101)
    a = np.sin(np.pi * t)
    assert gauge_distance((t, a), (t, a)) == 0.0
    assert gauge_distance((t, a), (t, a + 0.05)) == pytest.approx(0.05)


@pytest.mark.validation  # runs every variant
def test_compare_runs_each_variant_and_writes_table_and_plot(tmp_path, capsys):
    code = cli.main(["compare", str(EXAMPLES / "elastic_bar_impact_1d.json"), "--vary", "bodies.flyer.velocity=[50],[100]",
                     "--set", "time.end=2 us", "-o", str(tmp_path), "--quiet"])
    assert code == 0
    table = json.loads((tmp_path / "elastic_bar_impact_1d_compare.json").read_text())
    assert table["gauge"] == "mid" and table["quantity"] == "stress_xx"
    rows = table["variants"]
    assert [r["variant"] for r in rows] == ["bodies.flyer.velocity=[50]", "bodies.flyer.velocity=[100]"]
    assert rows[0]["gauge_distance"] == 0.0
    # elastic: twice the impact speed, twice the stress history, so the second lies as far
    # from the first as the first's own mean magnitude (SVK's nonlinearity: under 1 %)
    with h5py.File(rows[0]["file"]) as f:
        t, s = f["gauges/mid/time"][()], f["gauges/mid/stress_xx"][()]
    assert rows[1]["gauge_distance"] == pytest.approx(gauge_distance((t, s), (t, 2 * s)), rel=0.02)
    assert (tmp_path / "elastic_bar_impact_1d_compare.png").stat().st_size > 1000
    assert "bodies.flyer.velocity=[100]" in capsys.readouterr().out


def test_a_variant_that_does_not_validate_stops_the_comparison_before_any_run(tmp_path, capsys):
    code = cli.main(["compare", str(EXAMPLES / "elastic_bar_impact_1d.json"), "--vary", "time.cfl=0.3,2",
                     "-o", str(tmp_path), "--quiet"])
    assert code == 2
    assert capsys.readouterr().err.strip().endswith(
        "elastic_bar_impact_1d.json (variant time.cfl=2):\n  time.cfl: must be at most 0.5, got 2")
    assert not list(tmp_path.glob("*.h5"))


def test_sweep_divides_every_spacing_and_reads_orders_from_the_distances():
    from sphdmg.tools.sweep import observed_orders, parse_refinements, refinement_variants

    assert parse_refinements("1,2,4") == [1.0, 2.0, 4.0]
    with pytest.raises(DeckError) as err:
        parse_refinements("2,1")
    assert str(err.value) == ("invalid deck:\n  --refine: expected two or more increasing factors > 0 separated by "
                              "commas, e.g. 1,2,4; got '2,1'")
    variants = refinement_variants(EXAMPLES / "elastic_bar_impact_1d.json", [1.0, 2.0])
    assert variants["spacing / 2"] == ["bodies.flyer.spacing=2.5e-05", "bodies.target.spacing=2.5e-05"]
    # distances from the finest falling as h^2 give order 2; the last two rows have no finer pair
    rows = [{"gauge_distance": d} for d in (0.4, 0.1, 0.025, 0.0)]
    observed_orders(rows, [1.0, 2.0, 4.0, 8.0])
    assert [r.get("order") for r in rows] == [pytest.approx(2.0), pytest.approx(2.0), None, None]


@pytest.mark.validation  # runs every resolution
def test_sweep_runs_the_deck_at_each_resolution(tmp_path):
    code = cli.main(["sweep", str(EXAMPLES / "elastic_bar_impact_1d.json"), "--refine", "1,2,4", "--quiet",
                     "--set", "time.end=2.8 us", "--set", "bodies.flyer.spacing=2e-4", "--set", "bodies.target.spacing=2e-4",
                     "-o", str(tmp_path)])
    assert code == 0
    table = json.loads((tmp_path / "elastic_bar_impact_1d_sweep.json").read_text())
    rows = table["variants"]
    assert table["against"] == "last" and [r["particles"] for r in rows] == [75, 150, 300]
    # the L1 error of a step wave falls with the spacing, and the finest is its own reference
    assert rows[0]["gauge_distance"] > rows[1]["gauge_distance"] > rows[2]["gauge_distance"] == 0.0
    # measured 1.32 here, 0.97 against a fourth level: a step converges at about first order in L1
    assert 0.5 < rows[0]["order"] < 2.0
    assert (tmp_path / "elastic_bar_impact_1d_sweep.png").stat().st_size > 1000


def test_a_gauge_or_quantity_the_deck_does_not_record_exits_2(tmp_path, capsys):
    deck = str(EXAMPLES / "elastic_bar_impact_1d.json")
    assert cli.main(["compare", deck, "--vary", "time.cfl=0.3", "--gauge", "tip", "-o", str(tmp_path)]) == 2
    assert capsys.readouterr().err.strip() == "invalid deck:\n  --gauge: the deck has no gauge 'tip'; it has mid"
    assert cli.main(["compare", deck, "--vary", "time.cfl=0.3", "--quantity", "pressure", "-o", str(tmp_path)]) == 2
    assert capsys.readouterr().err.strip() == ("invalid deck:\n  --quantity: gauge 'mid' records stress_xx, "
                                               "velocity_x, not 'pressure'")


def test_sweep_of_a_damaged_deck_reports_the_cut_and_the_broken_zone(tmp_path, capsys):
    """The flyer plate at 200 and 100 um: each run's first cut (solver.cuts) and the
    extent of its broken bonds, in the table, the JSON and the CSV. The converged
    hydrocode first fails at 4.75 mm."""
    code = cli.main(["sweep", str(EXAMPLES / "flyer_plate_1d.json"), "--refine", "1,2", "--workers", "0",
                     "--set", "time.end=5 us", *(f"--set=bodies.{b}.spacing=2e-4" for b in ("flyer", "target", "window")),
                     "-o", str(tmp_path)])
    assert code == 0
    assert "first cut (mm)" in capsys.readouterr().out
    rows = json.loads((tmp_path / "flyer_plate_1d_sweep.json").read_text())["variants"]
    for row in rows:
        assert row["first_cut_at"] == pytest.approx(4.75e-3, abs=0.5e-3)
        assert row["first_bond_failure"] <= row["first_cut_time"] < 5e-6
        assert row["broken_zone_min"] <= row["first_cut_at"] <= row["broken_zone_max"]
    header = (tmp_path / "flyer_plate_1d_sweep.csv").read_text().splitlines()[0].split(",")
    assert {"first_cut_at", "first_cut_time", "broken_zone_min", "broken_zone_max"} <= set(header)
