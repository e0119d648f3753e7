"""Exact (OpenSim) muscle geometry for the peer-matching modes, and the table's rough muscle cells."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from cuffguard.modeltools.osim_geometry import ROUGH_LIMITS, rough_muscles
from cuffguard.modeltools.peer import missing_reason

REASON = missing_reason()
needs_opensim = pytest.mark.skipif(REASON is not None, reason=REASON or "")


def test_rough_muscles_are_the_muscle_cells_touching_a_jump(table) -> None:
    # A smooth (linear) field everywhere, plus one 20 mm step of muscle 5's moment arm between
    # nodes 10 and 11 of plane_elv: the second differences see it at nodes 10 and 11, so for muscle
    # 5 cells 9, 10 and 11 along that axis (every cell of those slabs) are rough, and nothing else.
    shape = table.grid_shape
    n = len(table.names)
    grid = np.meshgrid(*[np.arange(s, dtype=float) for s in shape], indexing="ij")
    smooth = 1e-3 * (grid[0] + 0.5 * grid[1] - 0.3 * grid[2])
    lengths = np.broadcast_to(smooth[..., None], (*shape, n)).copy()
    arms = np.broadcast_to(smooth[..., None, None], (*shape, n, 3)).copy()
    dirs = np.broadcast_to(smooth[..., None, None], (*shape, n, 3)).copy()
    flat = dataclasses.replace(table, lengths=lengths, moment_arms=arms, directions=dirs)
    assert not rough_muscles(flat).any()
    stepped = arms.copy()
    stepped[11:, :, :, 5, 1] += 0.020
    rough = rough_muscles(dataclasses.replace(flat, moment_arms=stepped))
    assert np.flatnonzero(rough.any(axis=(0, 1, 2))).tolist() == [5]
    assert np.flatnonzero(rough[..., 5].any(axis=(1, 2))).tolist() == [9, 10, 11]
    assert rough[9:12, ..., 5].all()
    # Each field has its own limit: a 0.02 step of a pull direction is rough, a 0.1 mm length step not.
    dirs, lengths = dirs.copy(), lengths.copy()
    dirs[:, :, 20:, 3, 0] += 0.02
    lengths[:, 15:, :, 7] += 1e-4
    rough = rough_muscles(dataclasses.replace(flat, lengths=lengths, directions=dirs))
    assert np.flatnonzero(rough.any(axis=(0, 1, 2))).tolist() == [3]
    assert np.flatnonzero(rough[..., 3].any(axis=(0, 1))).tolist() == [18, 19, 20]


def test_the_committed_table_is_rough_for_a_fifth_of_the_muscle_cells(table) -> None:
    rough = rough_muscles(table)
    assert rough.shape == (*(s - 1 for s in table.grid_shape), len(table.names))
    assert 0.1 < rough.mean() < 0.3  # 20 % at ROUGH_LIMITS (docs/validation.md)
    looser = rough_muscles(table, tuple(4 * x for x in ROUGH_LIMITS))
    assert looser.mean() < rough.mean() and not (looser & ~rough).any()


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
    # The batch form (static_forces uses it) is the same evaluation pose by pose.
    poses = np.array([[0.1, 0.8, -0.2], [-0.4, 1.9, 0.6]])
    lengths, arms, dirs = exact.evaluate_many(poses)
    for p, l_p, a_p, d_p in zip(poses, lengths, arms, dirs, strict=True):
        g = exact.evaluate(p)
        np.testing.assert_array_equal(l_p, g.lengths_m)
        np.testing.assert_array_equal(a_p, g.moment_arms_m)
        np.testing.assert_array_equal(d_p, g.directions)
    with pytest.raises(ValueError, match="poses"):
        exact.evaluate_many([[0.0, np.nan, 0.0]])


@needs_opensim
@pytest.mark.opensim
def test_hybrid_geometry_asks_opensim_only_for_rough_muscles(table, exact) -> None:
    from cuffguard.modeltools.defaults import reference_model_path
    from cuffguard.modeltools.osim_geometry import OsimGeometry
    from cuffguard.muscles.geometry import MuscleGeometry

    hybrid = OsimGeometry(table, reference_model_path(), where="rough")
    interp = MuscleGeometry(table)
    rough = rough_muscles(table)

    def centre(cell):
        return np.array([0.5 * (table.axes[d][cell[d]] + table.axes[d][cell[d] + 1]) for d in range(3)])

    smooth_cell = np.argwhere(~rough.any(axis=-1))[0]
    q = centre(smooth_cell)
    hybrid.exact_calls = hybrid.exact_muscles = 0
    np.testing.assert_array_equal(hybrid.evaluate(q).moment_arms_m, interp.evaluate(q).moment_arms_m)
    assert hybrid.exact_calls == 0
    # A cell rough for some muscles only: those come from OpenSim (equal to the exact geometry), the
    # others from the table, unchanged.
    counts = rough.sum(axis=-1)
    cell = np.argwhere((counts > 0) & (counts < len(table.names) // 2))[0]
    q = centre(cell)
    which = rough[tuple(cell)]
    got, ref, tab = hybrid.evaluate(q), exact.evaluate(q), interp.evaluate(q)
    np.testing.assert_allclose(got.moment_arms_m[which], ref.moment_arms_m[which], rtol=0, atol=1e-15)
    np.testing.assert_array_equal(got.lengths_m[~which], tab.lengths_m[~which])
    np.testing.assert_array_equal(got.directions[~which], tab.directions[~which])
    assert hybrid.exact_calls == 1 and hybrid.exact_muscles == int(which.sum())
    # Switched to "everywhere" at the same pose (the re-solve), OpenSim adds only the other muscles.
    hybrid.set_where("everywhere")
    full = hybrid.evaluate(q)
    assert hybrid.exact_calls == 2 and hybrid.exact_muscles == len(table.names)
    np.testing.assert_allclose(full.moment_arms_m, ref.moment_arms_m, rtol=0, atol=1e-15)
    np.testing.assert_array_equal(full.lengths_m, ref.lengths_m)
    hybrid.set_where("rough")
    np.testing.assert_array_equal(hybrid.evaluate(q).lengths_m[~which], tab.lengths_m[~which])
    with pytest.raises(ValueError, match="where"):
        OsimGeometry(table, reference_model_path(), where="sometimes")


@needs_opensim
@pytest.mark.opensim
@pytest.mark.parametrize("geometry", ["opensim", "hybrid"])
def test_peer_matching_modes_match_the_peer_bundle_by_bundle(geometry) -> None:
    from cuffguard.modeltools.peer_compare import compare_with_peer

    rep = compare_with_peer(count=8, seed=99, geometry=geometry, cone="circular")
    print(f"\n{geometry} geometry + circular cone, {rep['poses_compared']} poses: MAE {rep['mae']:.5f}, "
          f"r {rep['pearson_r']:.4f}, worst cuff {rep['cuff_worst']:.3f}, "
          f"OpenSim for {rep['geometry_exact_fraction']:.0%} of the muscles")
    assert rep["poses_compared"] >= 7 and rep["geometry"] == geometry
    assert rep["geometry_fallbacks"] == 0
    if geometry == "opensim":
        assert rep["geometry_exact_calls"] == 8 and rep["geometry_exact_fraction"] == 1.0
    else:
        assert 0.0 < rep["geometry_exact_fraction"] < 0.8 and 0 <= rep["exact_resolves"] <= 8
    # 300 poses (docs/validation.md): MAE ≤ 0.0005, worst cuff bundle ≤ 0.05.
    assert rep["mae"] < 0.005 and rep["pearson_r"] > 0.99 and rep["cuff_worst"] < 0.1
    met = rep["targets_met"]
    assert met["mae"] and met["pearson_r"] and met["cuff_worst"]  # the speed ratio depends on the peer's run


def test_the_best_peer_answer_is_the_lower_objective_of_its_two_starts(tmp_path) -> None:
    # Two cached peer runs of the same three poses: per pose the answer with the lower objective
    # Σ a² + 10 Σ r² is kept (a failed solve counts as infinitely costly), and the poses where the
    # starts differ by more than 1 % are counted. The cache is keyed by how the peer started.
    import json

    from cuffguard.modeltools.peer_compare import peer_answers, peer_objective, random_poses

    poses = random_poses(3, 8)
    names = ["A", "B"]

    def run(acts, reserves, ok, independent):
        return {"muscles": names, "activations": acts, "reserves_nm": reserves, "success": ok,
                "gh_angle_deg": [[1.0, 19.0]] * 3, "seconds": [0.1, 0.2, 0.3], "poses": poses.tolist(),
                "independent": independent}

    zero = [[0.0, 0.0, 0.0]] * 3
    fresh = run([[0.5, 0.5], [0.1, 0.1], [0.3, 0.3]], [[0, 0, 1.0], [0, 0, 0], [0, 0, 0]], [True, True, True], True)
    warm = run([[0.4, 0.4], [0.9, 0.9], [0.3, 0.3]], zero, [True, True, False], False)
    (tmp_path / "peer-8-3.json").write_text(json.dumps(fresh))
    (tmp_path / "peer-8-3-warm.json").write_text(json.dumps(warm))
    best = peer_answers(poses, 8, tmp_path, "best")
    np.testing.assert_allclose(best["activations"], [[0.4, 0.4], [0.1, 0.1], [0.3, 0.3]])
    np.testing.assert_allclose(best["reserves_nm"], zero)
    assert best["success"].tolist() == [True, True, True] and best["starts_differ"] == 2
    np.testing.assert_allclose(peer_objective({k: np.asarray(v) for k, v in warm.items() if k != "muscles"}),
                               [0.32, 1.62, np.inf])
    fresh_only = peer_answers(poses, 8, tmp_path, "fresh")
    np.testing.assert_allclose(fresh_only["activations"], fresh["activations"])
    with pytest.raises(ValueError, match="peer start"):
        peer_answers(poses, 8, tmp_path, "sometimes")
