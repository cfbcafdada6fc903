"""A kernel cache written from other sources is cleared, not loaded (sphdmg._jit)."""

from pathlib import Path

import sphdmg._jit
import sphdmg.core.kinematics
from sphdmg._jit import clear_if_stale


def _fake_cache(folder: Path) -> list[Path]:
    files = [folder / "kinematics.deformation_and_stress-84.py311.nbi", folder / "kinematics.f-84.py311.1.nbc"]
    for f in files:
        f.write_bytes(b"compiled")
    return files


def test_a_cache_from_other_sources_is_emptied_once(tmp_path):
    files = _fake_cache(tmp_path)
    keep = tmp_path / "kinematics.cpython-311.pyc"
    keep.write_bytes(b"bytecode")
    assert clear_if_stale(tmp_path, "sources A")  # no stamp: written by an unknown version
    assert not any(f.exists() for f in files) and keep.exists()
    files = _fake_cache(tmp_path)
    assert not clear_if_stale(tmp_path, "sources A")  # what these sources compiled stays
    assert all(f.exists() for f in files)
    assert clear_if_stale(tmp_path, "sources B")  # an edit anywhere in the package
    assert not any(f.exists() for f in files)


def test_a_missing_cache_folder_is_made_and_stamped(tmp_path):
    folder = tmp_path / "__pycache__"
    clear_if_stale(folder, "sources A")
    assert (folder / "sphdmg-sources").read_text() == "sources A"


def test_the_package_caches_carry_the_current_sources():
    folder = Path(sphdmg.core.kinematics.deformation_and_stress.threaded._cache._cache_path)
    assert (folder / "sphdmg-sources").read_text() == sphdmg._jit._SOURCES
