"""`sphdmg plot OUT.h5 --damage`: the panels a broken laminate and a broken block get,
what they are drawn from, and the refusals (exit 2, one line naming the file)."""

import numpy as np
import pytest

from conftest import EXAMPLES, cracking_block, deck_from
from sphdmg import cli
from sphdmg.solver.run import run
from sphdmg.tools.bench.speed import impact_deck

pytestmark = pytest.mark.validation  # whole runs


@pytest.fixture
def panels(monkeypatch):
    """Per saved figure, per visible panel: its title and the colours' values drawn."""
    from matplotlib.figure import Figure

    shown, save = [], Figure.savefig

    def keep(self, *args, **kwargs):
        shown.append([(ax.get_title(), [c.get_array() for c in ax.collections])
                      for ax in self.axes if ax.get_visible()])
        return save(self, *args, **kwargs)

    monkeypatch.setattr(Figure, "savefig", keep)
    return shown


def _run(deck, path):
    run(deck, output=path, progress=False)
    return path


def test_a_broken_laminate_gets_a_map_per_ply_its_interfaces_fragments_and_the_ball(tmp_path, capsys, panels):
    d = impact_deck(EXAMPLES, "ball_cross_ply_impact.json", 4)  # [0/90]s, the ball on top
    d["time"]["end"] = "4 us"  # the first bonds fail at 2.7 us
    d["gauges"]["whole_ball"] = {"type": "body", "body": "ball", "record": ["force_z", "velocity_z"]}
    out = _run(deck_from(d), tmp_path / "ball.h5")
    assert cli.main(["plot", str(out), "--damage"]) == 0
    assert capsys.readouterr().out.strip() == f"damage plot: {tmp_path / 'ball_damage.png'}"
    assert (tmp_path / "ball_damage.png").stat().st_size > 0
    titles = [title for title, _ in panels[0]]
    assert titles == ["plate: ply 1 of 4, 0° (back face)", "plate: ply 2 of 4, 90°", "plate: ply 3 of 4, 90°",
                      "plate: ply 4 of 4, 0° (front face)", "interfaces from the lowest up (grey: plies of one angle)",
                      titles[5], "whole_ball: force z", "whole_ball: velocity z"]
    assert titles[5].startswith("plate: fragments: ")
    # the front ply is where the ball struck: damaged particles there carry a mode (> 0)
    front = panels[0][3][1][0]
    assert np.count_nonzero(front) > 0


def test_a_broken_block_gets_its_front_and_back_faces_and_its_fragments(tmp_path, panels):
    out = _run(deck_from(cracking_block().model_dump(mode="json"), **{"time.end": 2e-7}), tmp_path / "block.h5")
    assert cli.main(["plot", str(out), "--damage", "-o", str(tmp_path / "maps.png")]) == 0
    titles = [title for title, _ in panels[0]]
    assert titles[:2] == ["block: front face, mean damage", "block: back face, mean damage"]
    assert titles[2].startswith("block: fragments: ")
    assert max(np.max(values) for values in panels[0][0][1]) > 0.0  # the slab struck the top face


def test_a_run_without_damage_laws_exits_2_saying_so(tmp_path, capsys):
    d = impact_deck(EXAMPLES, "ball_cross_ply_impact.json", 4)
    del d["bodies"]["plate"]["damage"]
    d["time"]["end"] = "0.1 us"
    out = _run(deck_from(d), tmp_path / "elastic.h5")
    assert cli.main(["plot", str(out), "--damage"]) == 2
    err = capsys.readouterr().err
    assert err == (f"error: {out}: the run had no damage laws: nothing to map (plot the gauges without "
                   f"--damage)\n")


def test_damage_maps_one_file(tmp_path, capsys):
    a, b = tmp_path / "a.h5", tmp_path / "b.h5"
    a.write_bytes(b""), b.write_bytes(b"")
    assert cli.main(["plot", str(a), str(b), "--damage"]) == 2
    assert capsys.readouterr().err == "error: --damage: maps one result file, got 2\n"
