"""On-disk cache of the static force grid: keys and round trip (no solver needed)."""

from __future__ import annotations

import numpy as np

from cuffguard.control.fatigue_grid import GridAxes, build_static_grid
from cuffguard.session import grid_cache

GROUPS = {"infraspinatus": ("I",), "supraspinatus": ("S",)}


def _axes(step_deg: float = 30.0) -> GridAxes:
    return GridAxes.thesis(np.deg2rad(step_deg))


def test_key_changes_with_table_axes_groups_and_options() -> None:
    base = grid_cache.grid_key("abc", _axes(), GROUPS, "opts")
    assert base == grid_cache.grid_key("abc", _axes(), GROUPS, "opts")
    assert base != grid_cache.grid_key("abd", _axes(), GROUPS, "opts")
    assert base != grid_cache.grid_key("abc", _axes(20.0), GROUPS, "opts")
    assert base != grid_cache.grid_key("abc", _axes(), {"infraspinatus": ("I", "J"), "supraspinatus": ("S",)}, "opts")
    assert base != grid_cache.grid_key("abc", _axes(), GROUPS, "other")


def test_round_trip_keeps_forces_and_invalid_poses(tmp_path) -> None:
    def forces(p: np.ndarray) -> np.ndarray:
        f = np.column_stack([100 + p[:, 0], 50 + p[:, 1]])
        f[3] = np.nan
        return f

    grid = build_static_grid(_axes(), forces, ("I", "S"), GROUPS)
    path = tmp_path / "g.npz"
    grid_cache._save(path, grid, "k1")
    back = grid_cache._load(path, "k1")
    assert back is not None and back.names == grid.names and back.groups == grid.groups
    assert np.array_equal(back.valid, grid.valid) and not back.valid.ravel()[3]
    assert np.allclose(back.forces_n, grid.forces_n)
    assert grid_cache._load(path, "other-key") is None


def test_cache_dir_honours_environment(monkeypatch, tmp_path) -> None:
    monkeypatch.setenv("CUFFGUARD_CACHE_DIR", str(tmp_path))
    assert grid_cache.cache_dir() == tmp_path
    monkeypatch.delenv("CUFFGUARD_CACHE_DIR")
    monkeypatch.chdir(tmp_path)
    assert grid_cache.cache_dir() == tmp_path / "var" / "cache"


def test_total_force_grid_is_cached_apart_and_adds_passive_force(tmp_path) -> None:
    import pytest

    axes = _axes(30.0)
    active, key_a = grid_cache.load_or_build_grid(axes, directory=tmp_path, progress=False)
    total, key_t = grid_cache.load_or_build_grid(axes, directory=tmp_path, progress=False, force="total")
    assert key_a != key_t and len(list(tmp_path.glob("force-grid-*.npz"))) == 2
    ok = active.valid & total.valid
    diff = total.bundle_major[:, ok] - active.bundle_major[:, ok]
    assert diff.min() >= -1e-3 and diff.max() > 1.0  # passive fibre force ≥ 0, and some muscle is taut
    assert grid_cache.load_or_build_grid(axes, directory=tmp_path, progress=False)[1] == key_a  # from cache
    with pytest.raises(ValueError, match="force"):
        grid_cache.load_or_build_grid(axes, directory=tmp_path, progress=False, force="passive")
