"""Force–length curves (tabulated Millard 2012 vs Thelen fallback) and the stability pyramid."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cuffguard.muscles.cone import stability_cone
from cuffguard.muscles.force_length import TabulatedCurves, active_gain, passive_force


@pytest.fixture(scope="module")
def curves(table) -> TabulatedCurves:
    c = TabulatedCurves.from_table(table.curve_norm_length, table.active_force_length, table.passive_force_length)
    assert c is not None, "the committed table carries the model's sampled curves"
    return c


def test_millard_curve_landmarks(curves, table) -> None:
    n = len(table.names)
    lt = np.array([[0.3] * n, [1.0] * n, [1.7] * n, [1.9] * n, [3.5] * n])
    act, pas = curves.active_multiplier(lt), curves.passive_multiplier(lt)
    np.testing.assert_allclose(act[1], 1.0, atol=1e-6)  # peak at optimal fibre length
    np.testing.assert_allclose(act[[0, 3]], 0.0, atol=1e-6)  # minimum value 0 outside [0.4441, 1.8123]
    np.testing.assert_allclose(pas[1], 0.0, atol=1e-6)  # no passive force up to optimal length
    np.testing.assert_allclose(pas[2], 1.0, atol=1e-3)  # F_max at strain 0.7 (FiberForceLengthCurve default)
    assert np.all(pas[4] > pas[2])  # extrapolated linearly beyond the samples, not clamped


@given(x=st.floats(0.0, 2.9), y=st.floats(0.0, 2.9))
@settings(max_examples=50, deadline=None)
def test_passive_curve_is_monotone(curves, table, x, y) -> None:
    n = len(table.names)
    lo, hi = sorted((x, y))
    p = curves.passive_multiplier(np.array([[lo] * n, [hi] * n]))
    assert np.all(p[1] >= p[0] - 1e-12)


def test_tabulated_and_thelen_gains_agree_near_optimum(table, curves) -> None:
    # At optimal fibre length both curves give F_max·cos α and no passive force.
    lts, lopt, pen = table.tendon_slack_length_m, table.optimal_fiber_length_m, table.pennation_rad
    l_mt = lts + lopt * np.cos(pen)
    for c in (None, curves):
        np.testing.assert_allclose(active_gain(l_mt, table.f_max_n, lts, lopt, pen, c), table.f_max_n * np.cos(pen),
                                   rtol=1e-6)
        np.testing.assert_allclose(passive_force(l_mt, table.f_max_n, lts, lopt, pen, c), 0.0, atol=1e-6)


def test_curves_reject_bad_shapes() -> None:
    with pytest.raises(ValueError):
        TabulatedCurves(0.0, 0.1, np.zeros((2, 5)), np.zeros((2, 4)))
    with pytest.raises(ValueError):
        TabulatedCurves.from_table([0.0, 0.1, 0.3], np.zeros((1, 3)), np.zeros((1, 3)))
    assert TabulatedCurves.from_table([], np.zeros((0, 0)), np.zeros((0, 0))) is None


def _angles(cone, k: int = 2000) -> np.ndarray:
    """Angle to the axis of the pyramid's boundary, sampled around it (rays on the faces)."""
    axis = cone.axis
    u = np.cross(axis, [1.0, 0.0, 0.0])
    u /= np.linalg.norm(u)
    w = np.cross(axis, u)
    out = []
    for phi in np.linspace(0, 2 * np.pi, k, endpoint=False):
        d = math.cos(phi) * u + math.sin(phi) * w
        # largest tan t with n·(axis + t d) >= 0 for every face
        nd, na = cone.normals @ d, cone.normals @ axis
        t = np.min(np.where(nd < 0, -na / nd, np.inf))
        out.append(math.atan(t))
    return np.array(out)


@pytest.mark.parametrize("faces", [8, 16])
def test_pyramid_placements(faces) -> None:
    h, g, e = np.zeros(3), np.array([0.0, 0.0, 1.0]), np.array([math.tan(0.33), 0.0, 1.0])
    ins = stability_cone(h, g, e, faces, placement="inscribed")
    mid = stability_cone(h, g, e, faces, placement="mid")
    a_ins, a_mid = _angles(ins), _angles(mid)
    assert ins.outside_rad == pytest.approx(0.0, abs=1e-12)
    assert a_ins.max() <= 0.33 + 1e-9  # inscribed: never outside the circle
    assert a_mid.max() == pytest.approx(0.33 + mid.outside_rad, abs=1e-4)  # vertices outside by outside_rad
    assert a_mid.min() < 0.33 < a_mid.max()  # straddles the circle
    # straddles it symmetrically (in tan): no bias on average
    assert abs(np.mean(np.tan(a_mid)) / math.tan(0.33) - 1.0) < abs(np.mean(np.tan(a_ins)) / math.tan(0.33) - 1.0)
    with pytest.raises(ValueError):
        stability_cone(h, g, e, faces, placement="circumscribed")
