"""The project's own muscle geometry table (pure data, arrays only).

A table samples a musculoskeletal model over a rectilinear grid of the three free glenohumeral
coordinates ``q = (plane_elv, shoulder_elv, axial_rot)`` [rad] (OpenSim coordinate definitions of
the reference model) and stores, per grid pose and muscle:

- ``lengths`` [m], shape (n_pe, n_se, n_ar, n): musculotendon length;
- ``moment_arms`` [m], shape (n_pe, n_se, n_ar, n, 3): moment arm about each coordinate;
- ``directions`` [-], shape (n_pe, n_se, n_ar, n, 3): the net force that one newton of muscle
  tension applies to the arm (humerus + forearm + hand, a rigid body since the elbow is welded),
  in the model's ground frame. It is the sum of the unit vectors along every path segment that
  leaves an arm body towards a shoulder body (for the reference model: one segment, the last one
  before the humerus/wrap contact), so it is a unit vector for single-crossing muscles.

plus per muscle the Hill parameters, and the arm's segment parameters, joint axes and glenoid
markers (all in SI units; vectors in the ground frame unless the field name says ``_humerus``).
Since the scapula is locked in the reference model, the ground frame is fixed to the scapula.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

COORDINATES: tuple[str, str, str] = ("plane_elv", "shoulder_elv", "axial_rot")
ARM_SEGMENTS: tuple[str, ...] = ("humerus", "ulna", "radius", "hand")

Array = NDArray[np.float64]


@dataclass(frozen=True)
class SegmentParams:
    """Rigid arm segments in the humerus frame: masses [kg], CoMs [m], inertias about CoM [kg·m²]."""

    names: tuple[str, ...]
    masses_kg: Array  # (m,)
    coms_humerus_m: Array  # (m, 3)
    inertias_humerus_kgm2: Array  # (m, 3, 3), about each segment's CoM, humerus-frame axes


@dataclass(frozen=True)
class JointParams:
    """Glenohumeral CustomJoint: parent-frame pose in ground and the three body-fixed rotation axes.

    The humerus orientation in ground is ``parent_rotation @ R(axes[0], q0) @ R(axes[1], q1) @
    R(axes[2], q2)`` and its origin (the humeral head centre) is ``parent_origin_m``.
    """

    parent_origin_m: Array  # (3,)
    parent_rotation: Array  # (3, 3)
    axes: Array  # (3, 3) unit rotation axes, row i for coordinate i
    gravity_m_s2: Array  # (3,) in ground
    elbow_center_humerus_m: Array  # (3,) where the brace and force sensor sit (ulna origin)


@dataclass(frozen=True)
class GlenoidParams:
    """Glenoid markers (ground) and humeral head centre (humerus frame), for the stability cone."""

    center_m: Array
    edge_m: Array
    humeral_head_humerus_m: Array


@dataclass(frozen=True)
class GeometryTable:
    """Sampled muscle geometry; see the module docstring for shapes and frames."""

    names: tuple[str, ...]
    axes: tuple[Array, Array, Array]
    lengths: Array
    moment_arms: Array
    directions: Array
    f_max_n: Array
    optimal_fiber_length_m: Array
    tendon_slack_length_m: Array
    pennation_rad: Array
    segments: SegmentParams
    joint: JointParams
    glenoid: GlenoidParams
    content_hash: str = ""
    metadata: dict = field(default_factory=dict)
    #: OpenSim reference values at a few poses, for checks that need no OpenSim: q (k, 3) [rad],
    #: humerus rotation (k, 3, 3) in ground, gravity-only generalized forces (k, 3) [N·m].
    check_q: Array = field(default_factory=lambda: np.zeros((0, 3)))
    check_humerus_rotation: Array = field(default_factory=lambda: np.zeros((0, 3, 3)))
    check_gravity_torque_nm: Array = field(default_factory=lambda: np.zeros((0, 3)))
    #: The model's fibre force–length curves sampled from OpenSim (empty: Thelen fallback, see
    #: :mod:`cuffguard.muscles.force_length`): uniform normalised fibre lengths (k,) and the
    #: active and passive multipliers per muscle (n, k).
    curve_norm_length: Array = field(default_factory=lambda: np.zeros(0))
    active_force_length: Array = field(default_factory=lambda: np.zeros((0, 0)))
    passive_force_length: Array = field(default_factory=lambda: np.zeros((0, 0)))

    def __post_init__(self) -> None:
        n = len(self.names)
        shape = tuple(len(a) for a in self.axes)
        if len(self.axes) != 3 or any(s < 2 for s in shape):
            raise ValueError(f"need three grid axes with >= 2 samples each, got shape {shape}")
        for a in self.axes:
            if np.any(np.diff(a) <= 0):
                raise ValueError("grid axes must be strictly increasing")
        expected = {
            "lengths": (*shape, n),
            "moment_arms": (*shape, n, 3),
            "directions": (*shape, n, 3),
        }
        for key, want in expected.items():
            got = np.shape(getattr(self, key))
            if got != want:
                raise ValueError(f"{key} has shape {got}, expected {want}")
        for key in ("f_max_n", "optimal_fiber_length_m", "tendon_slack_length_m", "pennation_rad"):
            if np.shape(getattr(self, key)) != (n,):
                raise ValueError(f"{key} must have shape ({n},)")
        k = np.size(self.curve_norm_length)
        if k and any(np.shape(getattr(self, c)) != (n, k) for c in ("active_force_length", "passive_force_length")):
            raise ValueError(f"force-length curves must have shape ({n}, {k})")
        if np.any(np.asarray(self.f_max_n) <= 0):
            raise ValueError("f_max_n must be positive")

    @property
    def grid_shape(self) -> tuple[int, int, int]:
        return (len(self.axes[0]), len(self.axes[1]), len(self.axes[2]))

    @property
    def lower(self) -> Array:
        return np.array([a[0] for a in self.axes])

    @property
    def upper(self) -> Array:
        return np.array([a[-1] for a in self.axes])
