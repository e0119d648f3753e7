"""The robot set-up's reach over the balancer's pose grid (robotsim/reach_grid.py, config.tool_from_geometry)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cuffguard.biomech.robot_angles import BraceGeometry
from cuffguard.control.fatigue_grid import GridAxes
from cuffguard.robotsim.config import PLACEMENTS, SimConfig, tool_from_geometry
from cuffguard.robotsim.reach import reachability
from cuffguard.robotsim.reach_grid import reach_grid, refine_mask

SHAPE = (11, 9, 13)


def _brute(shape, inside):
    idx = np.argwhere(np.ones(shape, dtype=bool))
    return inside(idx).reshape(shape)


@settings(max_examples=40, deadline=None)
@given(normal=st.tuples(*[st.floats(-1, 1, allow_nan=False)] * 3).filter(lambda n: np.linalg.norm(n) > 0.1),
       offset=st.floats(-15, 15), stride=st.integers(1, 6))
def test_a_half_space_is_mapped_exactly_and_with_fewer_evaluations(normal, offset, stride) -> None:
    # A box whose eight corners lie on one side of a plane lies wholly on that side, so for a half-space
    # the refinement must agree with evaluating every cell.
    n = np.array(normal)
    calls: list[int] = []

    def inside(idx):
        calls.append(len(idx))
        return idx @ n <= offset

    mask, count = refine_mask(SHAPE, inside, stride)
    np.testing.assert_array_equal(mask, _brute(SHAPE, lambda i: i @ n <= offset))
    assert count == sum(calls) <= np.prod(SHAPE)
    if stride == 1:
        assert count == np.prod(SHAPE)


@settings(max_examples=40, deadline=None)
@given(centre=st.tuples(*[st.floats(0, 12)] * 3), radius=st.floats(0.5, 9), stride=st.integers(2, 6))
def test_a_convex_set_is_never_overstated(centre, radius, stride) -> None:
    # All eight corners inside a convex set put the whole box inside it: the map may miss cells of a
    # ball at its rim, never call a cell outside it reachable.
    def inside(idx):
        return np.linalg.norm(idx - np.array(centre), axis=1) <= radius

    mask, _ = refine_mask(SHAPE, inside, stride)
    truth = _brute(SHAPE, inside)
    assert not np.any(mask & ~truth)


def test_the_coarse_lattice_saves_most_evaluations_on_a_smooth_set() -> None:
    def inside(idx):
        return np.linalg.norm(idx - np.array([2.0, 3.0, 4.0]), axis=1) <= 8.0

    mask, count = refine_mask((35, 30, 33), inside, 4)
    truth = _brute((35, 30, 33), inside)
    assert count < 0.25 * truth.size
    assert (mask != truth).sum() <= 0.002 * truth.size


def test_a_bad_stride_is_refused() -> None:
    with pytest.raises(ValueError, match="stride"):
        refine_mask(SHAPE, lambda idx: np.ones(len(idx), dtype=bool), 0)


def test_the_map_puts_each_pose_in_its_own_cell() -> None:
    # Axes of three different lengths: a transposed index order would not even have the right shape,
    # and with stride 1 every cell is the reachability criterion at that very pose.
    axes = GridAxes(np.radians([-80.0, 0.0, 40.0, 80.0]), np.radians([0.0, 72.0, 144.0]), np.radians([-80.0, 90.0]))
    geom = SimConfig().geometry
    got = reach_grid(axes, geom, stride=1)
    poses = axes.poses()
    r_bp, p_bp, _, _ = geom.arrays()
    want = reachability(r_bp, p_bp, geom.humerus_m, poses, tool=SimConfig().tool, gravity_base=geom.gravity_base)
    assert got.reachable.shape == axes.shape == (2, 3, 4)
    np.testing.assert_array_equal(got.reachable.ravel(), want.reachable)
    assert got.evaluated == len(poses) and 0.0 < got.fraction < 1.0


@pytest.mark.parametrize("name", sorted(PLACEMENTS))
def test_the_tool_a_set_up_describes_is_the_simulators_own(name) -> None:
    cfg = SimConfig(tool=PLACEMENTS[name].tool())
    tool = tool_from_geometry(cfg.geometry)
    for frame in ("brace_in_flange", "sensor_in_flange"):
        a, b = getattr(tool, frame)(), getattr(cfg.tool, frame)()
        np.testing.assert_allclose(a.rotation, b.rotation, atol=1e-12)
        np.testing.assert_allclose(a.translation, b.translation, atol=1e-12)
    np.testing.assert_allclose(tool.brace_com_in_sensor, cfg.tool.brace_com_in_sensor, atol=1e-12)
    assert tool.brace_mass_kg == cfg.tool.brace_mass_kg


@pytest.mark.parametrize("bad", [{"brace_in_flange_pos": (0.0, 0.0, 0.01)},  # brace inside the sensor
                                 {"brace_in_flange_pos": (0.5, 0.0, 0.11)}])  # a 0.5 m bracket
def test_a_set_up_no_iiwa_tool_describes_is_refused(bad) -> None:
    with pytest.raises(ValueError):
        tool_from_geometry(BraceGeometry(**bad))
