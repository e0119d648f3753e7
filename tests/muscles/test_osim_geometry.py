"""Exact (OpenSim) muscle geometry for the peer-matching mode, and the table's seam cells."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from cuffguard.modeltools.osim_geometry import SEAM_SECOND_DIFFERENCE_M, seam_cells
from cuffguard.modeltools.peer import missing_reason

REASON = missing_reason()
needs_opensim = pytest.mark.skipif(REASON is not None, reason=REASON or "")


def test_seam_cells_are_the_cells_touching_a_jump(table) -> None:
    # A smooth (linear) field everywhere, plus one 20 mm step of one muscle between nodes 10 and 11
    # of plane_elv: the second differences see it at nodes 10 and 11, so cells 9, 10 and 11 along
    # that axis (every cell of those slabs) are seam cells, and no other.
    shape = table.grid_shape
    n = len(table.names)
    grid = np.meshgrid(*[np.arange(s, dtype=float) for s in shape], indexing="ij")
    smooth = 1e-3 * (grid[0] + 0.5 * grid[1] - 0.3 * grid[2])
    arms = np.broadcast_to(smooth[..., None, None], (*shape, n, 3)).copy()
    assert not seam_cells(dataclasses.replace(table, moment_arms=arms)).any()
    arms[11:, :, :, 5, 1] += 0.020
    cells = seam_cells(dataclasses.replace(table, moment_arms=arms))
    flagged = np.flatnonzero(cells.any(axis=(1, 2)))
    assert flagged.tolist() == [9, 10, 11]
    assert cells[9:12].all()


def test_the_committed_table_has_seams_but_is_mostly_smooth(table) -> None:
    cells = seam_cells(table)
    assert 0.1 < cells.mean() < 0.6  # 35 % at 2 mm (docs/validation.md)
    assert seam_cells(table, 10 * SEAM_SECOND_DIFFERENCE_M).mean() < cells.mean()


def test_the_comparison_names_which_targets_it_meets() -> None:
    from cuffguard.modeltools.peer_compare import targets_met

    report = {"mae": 0.0005, "pearson_r": 1.0, "cuff_worst": 0.046, "speed_ratio": 7.0}
    assert targets_met(report) == {"mae": True, "pearson_r": True, "cuff_worst": True, "speed_ratio": False}
    edge = {"mae": 0.02, "pearson_r": 0.9, "cuff_worst": 0.1, "speed_ratio": 30.0}  # bounds included
    assert all(targets_met(edge).values())
    assert not targets_met({**edge, "cuff_worst": 0.1001})["cuff_worst"]


@pytest.fixture(scope="module")
def exact(table):
    from cuffguard.modeltools.defaults import reference_model_path
    from cuffguard.modeltools.osim_geometry import OsimGeometry

    return OsimGeometry(table, reference_model_path())


@needs_opensim
@pytest.mark.opensim
def test_exact_geometry_equals_the_table_at_its_grid_nodes(table, exact) -> None:
    # The table was sampled from the same OpenSim calls: at a node the two agree to its quantisation.
    rng = np.random.default_rng(4)
    idx = [rng.integers(0, s, 6) for s in table.grid_shape]
    for i, j, k in zip(*idx, strict=True):
        q = np.array([table.axes[0][i], table.axes[1][j], table.axes[2][k]])
        g = exact.evaluate(q)
        np.testing.assert_allclose(g.lengths_m, table.lengths[i, j, k], atol=5e-5)
        np.testing.assert_allclose(g.moment_arms_m, table.moment_arms[i, j, k], atol=2e-5)
        np.testing.assert_allclose(g.directions, table.directions[i, j, k], atol=2e-3)
    assert exact.fallbacks == 0


@needs_opensim
@pytest.mark.opensim
def test_hybrid_geometry_asks_opensim_only_in_seam_cells(table) -> None:
    from cuffguard.modeltools.defaults import reference_model_path
    from cuffguard.modeltools.osim_geometry import OsimGeometry
    from cuffguard.muscles.geometry import MuscleGeometry

    hybrid = OsimGeometry(table, reference_model_path(), where="seams")
    cells = seam_cells(table)
    smooth = np.argwhere(~cells)[0]
    q = np.array([0.5 * (table.axes[d][smooth[d]] + table.axes[d][smooth[d] + 1]) for d in range(3)])
    np.testing.assert_array_equal(hybrid.evaluate(q).moment_arms_m, MuscleGeometry(table).evaluate(q).moment_arms_m)
    assert hybrid.exact_calls == 0
    seam = np.argwhere(cells)[0]
    q = np.array([0.5 * (table.axes[d][seam[d]] + table.axes[d][seam[d] + 1]) for d in range(3)])
    hybrid.packed(q.tolist())
    assert hybrid.exact_calls == 1
    with pytest.raises(ValueError, match="where"):
        OsimGeometry(table, reference_model_path(), where="sometimes")


@needs_opensim
@pytest.mark.opensim
def test_peer_matching_mode_matches_the_peer_bundle_by_bundle() -> None:
    from cuffguard.modeltools.peer_compare import compare_with_peer

    rep = compare_with_peer(count=8, seed=99, geometry="opensim", cone="circular")
    print(f"\nexact geometry + circular cone, {rep['poses_compared']} poses: MAE {rep['mae']:.5f}, "
          f"r {rep['pearson_r']:.4f}, worst cuff {rep['cuff_worst']:.3f}")
    assert rep["poses_compared"] >= 7 and rep["geometry"] == "opensim"
    assert rep["geometry_exact_calls"] >= 8 and rep["geometry_fallbacks"] == 0
    # 300 poses (docs/validation.md): MAE ≤ 0.0005, worst cuff bundle ≤ 0.03.
    assert rep["mae"] < 0.005 and rep["pearson_r"] > 0.99 and rep["cuff_worst"] < 0.1
    met = rep["targets_met"]
    assert met["mae"] and met["pearson_r"] and met["cuff_worst"]  # the speed ratio depends on the peer's run
