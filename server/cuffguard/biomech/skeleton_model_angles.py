"""Skeleton frame → shoulder angles in the muscle model's coordinates (plane_elv, shoulder_elv,
axial_rot) [rad], for camera-mode sessions (pure).

The camera gives joint positions; ``model_angles.humerus_rotation_to_model_q`` (the one conversion
the robot path uses too) needs the humerus orientation relative to the thorax, R_TH, in its axes
(thorax: x anterior, y up, z to the right; humerus: y from the elbow up to the humeral head, x
anterior at rest). Built here from the joints (Kinect v2 names, camera space):

* thorax: y = SpineMid → SpineShoulder (the trunk axis; the recording's up when SpineMid is
  missing), z = ShoulderLeft → ShoulderRight made ⊥ y (SpineShoulder → Shoulder of the side when
  only one shoulder is tracked), x = y × z;
* humerus: y_h = Elbow → Shoulder; x_h = the forearm direction Elbow → Wrist (Hand when there is no
  Wrist) made ⊥ y_h, because at zero axial rotation the flexed forearm points anteriorly (the
  elbow flexion axis ≈ the humerus z axis); z_h = x_h × y_h;
* a left arm is mirrored onto the right model (thorax z negated), as the robot path does.

Axial rotation is not observable with a straight elbow (no forearm direction off the humerus
axis): within ``straight_deg`` of straight the previous frame's x_h (made ⊥ the new y_h) is kept,
or, for the first frame, the thorax's anterior axis, and the result says so (``axial_observed``).
An orientation the model joint cannot reach gives None.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

Array = NDArray[np.float64]


def _unit(v: Array) -> Array | None:
    n = float(np.linalg.norm(v))
    return v / n if math.isfinite(n) and n > 1e-6 else None


def _get(joints: Mapping[str, ArrayLike], name: str) -> Array | None:
    p = joints.get(name)
    if p is None:
        return None
    a = np.asarray(p, dtype=float).reshape(3)
    return a if np.all(np.isfinite(a)) else None


def thorax_axes(joints: Mapping[str, ArrayLike], side: str = "right",
                up: ArrayLike = (0.0, 1.0, 0.0)) -> Array | None:
    """Columns x (anterior), y (up), z (right) of the thorax in camera space, or None if undefined."""
    s = side.capitalize()
    ss, sm = _get(joints, "SpineShoulder"), _get(joints, "SpineMid")
    y = _unit(ss - sm) if ss is not None and sm is not None else _unit(np.asarray(up, dtype=float))
    sl, sr = _get(joints, "ShoulderLeft"), _get(joints, "ShoulderRight")
    own = _get(joints, f"Shoulder{s}")
    if sl is not None and sr is not None:
        lat = sr - sl
    elif ss is not None and own is not None:
        lat = own - ss if side == "right" else ss - own
    else:
        return None
    if y is None:
        return None
    z = _unit(lat - (lat @ y) * y)
    if z is None:
        return None
    return np.column_stack([np.cross(y, z), y, z])


@dataclass(frozen=True)
class SkeletonAngles:
    """Model coordinates q = (plane_elv, shoulder_elv, axial_rot) [rad], the thorax-relative humerus
    rotation it came from, and whether axial rotation was seen (elbow bent) or carried over."""

    q: Array
    r_thorax_humerus: Array
    axial_observed: bool


def humerus_in_thorax(joints: Mapping[str, ArrayLike], side: str, thorax: Array,
                      previous_x: Array | None = None, straight_deg: float = 20.0) -> tuple[Array, bool] | None:
    """R_TH (columns x_h, y_h, z_h in thorax axes, right-arm model) and whether x_h is observed."""
    s = side.capitalize()
    sh, el = _get(joints, f"Shoulder{s}"), _get(joints, f"Elbow{s}")
    end = _get(joints, f"Wrist{s}")
    end = _get(joints, f"Hand{s}") if end is None else end
    if sh is None or el is None or end is None:
        return None
    mirror = np.array([1.0, 1.0, -1.0 if side == "left" else 1.0])
    y_h = _unit(thorax.T @ (sh - el) * mirror)
    f = _unit(thorax.T @ (end - el) * mirror)
    if y_h is None or f is None:
        return None
    perp = f - (f @ y_h) * y_h
    observed = float(np.linalg.norm(perp)) > math.sin(math.radians(straight_deg))
    if not observed:
        for candidate in (previous_x, np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0])):
            if candidate is None:
                continue
            perp = candidate - (candidate @ y_h) * y_h
            if np.linalg.norm(perp) > 1e-3:
                break
    x_h = perp / np.linalg.norm(perp)
    return np.column_stack([x_h, y_h, np.cross(x_h, y_h)]), observed


class SkeletonModelAngles:
    """Frame by frame: joints → :class:`SkeletonAngles` (or None), carrying the humerus x axis over
    straight-elbow frames. ``model_frame`` defaults to the reference model's (``model_angles``)."""

    def __init__(self, side: str = "right", up: ArrayLike = (0.0, 1.0, 0.0), straight_deg: float = 20.0,
                 model_frame=None) -> None:
        if side not in ("right", "left"):
            raise ValueError(f"side must be 'right' or 'left', got {side!r}")
        if not 0.0 < straight_deg < 90.0:
            raise ValueError(f"straight_deg must lie in (0, 90), got {straight_deg!r}")
        self.side, self.up, self.straight_deg = side, np.asarray(up, dtype=float), straight_deg
        self.model_frame = model_frame
        self._previous_x: Array | None = None

    def __call__(self, joints: Mapping[str, ArrayLike]) -> SkeletonAngles | None:
        from cuffguard.biomech.model_angles import REFERENCE_FRAME, humerus_rotation_to_model_q

        thorax = thorax_axes(joints, self.side, self.up)
        if thorax is None:
            return None
        found = humerus_in_thorax(joints, self.side, thorax, self._previous_x, self.straight_deg)
        if found is None:
            return None
        r, observed = found
        try:
            q = humerus_rotation_to_model_q(r, self.model_frame or REFERENCE_FRAME)
        except ValueError:
            return None
        self._previous_x = r[:, 0]
        return SkeletonAngles(np.asarray(q, dtype=float), r, observed)


def skeleton_to_model_q(joints: Mapping[str, ArrayLike], side: str = "right",
                        up: ArrayLike = (0.0, 1.0, 0.0)) -> Array | None:
    """One frame, no history: (plane_elv, shoulder_elv, axial_rot) [rad] or None."""
    out = SkeletonModelAngles(side, up)(joints)
    return None if out is None else out.q
