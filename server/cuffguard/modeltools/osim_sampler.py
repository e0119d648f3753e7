"""Sample an OpenSim shoulder model into a :class:`~cuffguard.muscles.table.GeometryTable` (edge).

Needs the optional ``opensim`` extra (``pip install opensim``); it is imported lazily here and
nowhere else in the package. Lengths and moment arms come from OpenSim's own ``getLength`` and
``computeMomentArm``; the force direction on the arm from the muscle's current path (wrap points
included): the sum of unit vectors from each arm-body path point to its adjacent shoulder-body
point, i.e. the net pull of one newton of tension on the rigid arm.
"""

from __future__ import annotations

import datetime
import os
from collections.abc import Callable, Iterable, Sequence

import numpy as np

from cuffguard.muscles.table import (
    ARM_SEGMENTS,
    COORDINATES,
    GeometryTable,
    GlenoidParams,
    JointParams,
    SegmentParams,
)

#: Thesis range of motion [deg] (Engbers 2025, Sec. II-A): plane_elv, shoulder_elv, axial_rot.
THESIS_RANGE_DEG: tuple[tuple[float, float], ...] = ((-80.0, 80.0), (0.0, 144.0), (-80.0, 90.0))
#: Normalised fibre lengths over which the force–length curves are sampled, and the step.
CURVE_RANGE: tuple[float, float] = (0.0, 3.0)
CURVE_STEP = 0.002


def _import_opensim():
    try:
        import opensim
    except ImportError as exc:  # pragma: no cover - depends on the optional extra
        raise RuntimeError("building a table needs the optional 'opensim' extra: pip install opensim") from exc
    opensim.Logger.setLevelString("error")
    return opensim


def _vec(v) -> np.ndarray:
    return np.array([v.get(i) for i in range(3)], dtype=float)


def _rot(r) -> np.ndarray:
    m = r.asMat33()
    return np.array([[m.get(i, j) for j in range(3)] for i in range(3)], dtype=float)


class OsimShoulder:
    """A loaded OpenSim model with its three free glenohumeral coordinates."""

    def __init__(self, osim_path: str | os.PathLike, joint: str = "GlenoHumeral") -> None:
        osim = _import_opensim()
        self.osim = osim
        if not os.path.isfile(osim_path):
            raise ValueError(f"no such model file: {osim_path}")
        self.path = os.fspath(osim_path)
        self.model = osim.Model(self.path)
        self.state = self.model.initSystem()
        cs = self.model.getCoordinateSet()
        self.coords = [cs.get(name) for name in COORDINATES]
        self.joint = self.model.getJointSet().get(joint)
        ms = self.model.getMuscles()
        self.muscles = [ms.get(i) for i in range(ms.getSize())]
        self.names = tuple(m.getName() for m in self.muscles)
        self.paths = [osim.GeometryPath.safeDownCast(m.getPath()) for m in self.muscles]

    def set_pose(self, q: Sequence[float] | np.ndarray) -> None:
        for c, v in zip(self.coords, q, strict=True):
            c.setValue(self.state, float(v), False)
        self.model.realizePosition(self.state)

    def geometry(self, q: Sequence[float] | np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Lengths (n,), moment arms (n, 3) and arm force directions (n, 3) at pose ``q`` [rad]."""
        self.set_pose(q)
        s = self.state
        n = len(self.muscles)
        lengths = np.empty(n)
        arms = np.empty((n, 3))
        dirs = np.zeros((n, 3))
        for i, (mus, path) in enumerate(zip(self.muscles, self.paths, strict=True)):
            lengths[i] = mus.getLength(s)
            for j, c in enumerate(self.coords):
                arms[i, j] = path.computeMomentArm(s, c)
            pts = path.getCurrentPath(s)
            locs = [_vec(pts.get(k).getLocationInGround(s)) for k in range(pts.getSize())]
            on_arm = [pts.get(k).getParentFrame().getName() in ARM_SEGMENTS for k in range(pts.getSize())]
            for k in range(len(locs) - 1):
                if on_arm[k] != on_arm[k + 1]:
                    a, b = (k, k + 1) if on_arm[k] else (k + 1, k)
                    d = locs[b] - locs[a]
                    dirs[i] += d / np.linalg.norm(d)
        return lengths, arms, dirs

    def valid_geometry(self, q: Sequence[float] | np.ndarray, ref_lengths: np.ndarray, rng: np.random.Generator,
                       nudge_rad: float, tries: int, exact_first: bool = True,
                       evaluate: Callable[[np.ndarray], tuple] | None = None) -> tuple | None:
        """:meth:`geometry` (or ``evaluate``, a function with its signature and results) where OpenSim's
        wrapping succeeds: at ``q`` itself (``exact_first``), then at up to ``tries`` poses nudged by
        ±``nudge_rad``; a result is valid when every length lies within :data:`WRAP_FAILURE_M` of
        ``ref_lengths``. None if every attempt failed."""
        q = np.asarray(q, dtype=float)
        evaluate = evaluate or self.geometry
        for k in range(0 if exact_first else 1, tries + 1):
            geo = evaluate(q if k == 0 else q + rng.uniform(-nudge_rad, nudge_rad, 3))
            if np.all(np.abs(geo[0] - ref_lengths) <= WRAP_FAILURE_M):
                return geo
        return None

    def gravity_torque(self, q: Sequence[float]) -> np.ndarray:
        """Generalized forces [N·m] that hold the arm still at ``q`` against gravity (forces off)."""
        osim = self.osim
        fs = self.model.getForceSet()
        for i in range(fs.getSize()):
            fs.get(i).set_appliesForce(False)
        state = self.model.initSystem()
        for c, v in zip(self.coords, q, strict=True):
            c.setValue(state, float(v), False)
        self.model.realizeVelocity(state)
        udot = osim.Vector(state.getNU(), 0.0)
        tau = osim.InverseDynamicsSolver(self.model).solve(state, udot)
        out = np.array([tau.get(self._u_index(state, c)) for c in self.coords])
        for i in range(fs.getSize()):
            fs.get(i).set_appliesForce(True)
        self.state = self.model.initSystem()
        return out

    def _u_index(self, state, coord) -> int:
        """Index of ``coord``'s generalized speed in the state's u vector (found by probing)."""
        saved = coord.getSpeedValue(state)
        coord.setSpeedValue(state, 12345.0)
        u = state.getU()
        idx = [k for k in range(u.size()) if u.get(k) == 12345.0]
        coord.setSpeedValue(state, saved)
        if len(idx) != 1:
            raise ValueError(f"cannot locate the speed of {coord.getName()}")
        return idx[0]

    def humerus_rotation(self, q: Sequence[float]) -> np.ndarray:
        self.set_pose(q)
        return _rot(self.model.getBodySet().get("humerus").getTransformInGround(self.state).R())

    def force_length_curves(self, lo: float = CURVE_RANGE[0], hi: float = CURVE_RANGE[1],
                            step: float = CURVE_STEP) -> dict:
        """Each muscle's active and passive force–length multipliers on a uniform normalised-length
        axis, evaluated by OpenSim's own curve objects (Millard2012EquilibriumMuscle only)."""
        x = np.linspace(lo, hi, round((hi - lo) / step) + 1)
        act, pas = [], []
        for mus in self.muscles:
            mm = self.osim.Millard2012EquilibriumMuscle.safeDownCast(mus)
            if mm is None:
                raise ValueError(f"{mus.getName()} is not a Millard2012EquilibriumMuscle; cannot sample its curves")
            fa, fp = mm.getActiveForceLengthCurve(), mm.getFiberForceLengthCurve()
            act.append([fa.calcValue(float(v)) for v in x])
            pas.append([fp.calcValue(float(v)) for v in x])
        return {"curve_norm_length": x, "active_force_length": np.array(act), "passive_force_length": np.array(pas)}

    def static_params(self) -> dict:
        """Hill parameters, segments, joint and glenoid data (pose independent)."""
        m, s = self.model, self.state
        self.set_pose([0.0, 0.0, 0.0])
        bodies = m.getBodySet()
        hum = bodies.get("humerus")
        masses, coms, inertias = [], [], []
        for name in ARM_SEGMENTS:
            b = bodies.get(name)
            t = b.findTransformBetween(s, hum)  # body frame -> humerus frame
            r, p = _rot(t.R()), _vec(t.p())
            com = r @ _vec(b.getMassCenter()) + p
            mi = b.getInertia()
            mo, pr = _vec(mi.getMoments()), _vec(mi.getProducts())
            i_body = np.array([[mo[0], pr[0], pr[1]], [pr[0], mo[1], pr[2]], [pr[1], pr[2], mo[2]]])
            # OpenSim stores body inertia about the CoM (Body::inertia doc), axes of the body frame.
            masses.append(b.getMass())
            coms.append(com)
            inertias.append(r @ i_body @ r.T)
        parent = self.joint.getParentFrame().getTransformInGround(s)
        ct = osim_custom_axes(self.joint, self.osim)
        ulna = bodies.get("ulna").findTransformBetween(s, hum)
        mk = m.getMarkerSet()
        return {
            "f_max_n": np.array([x.getMaxIsometricForce() for x in self.muscles]),
            "optimal_fiber_length_m": np.array([x.getOptimalFiberLength() for x in self.muscles]),
            "tendon_slack_length_m": np.array([x.getTendonSlackLength() for x in self.muscles]),
            "pennation_rad": np.array([x.getPennationAngleAtOptimalFiberLength() for x in self.muscles]),
            "segments": SegmentParams(ARM_SEGMENTS, np.array(masses), np.array(coms), np.array(inertias)),
            "joint": JointParams(
                parent_origin_m=_vec(parent.p()),
                parent_rotation=_rot(parent.R()),
                axes=ct,
                gravity_m_s2=_vec(m.getGravity()),
                elbow_center_humerus_m=_vec(ulna.p()),
            ),
            "glenoid": GlenoidParams(
                center_m=_vec(mk.get("Glenoid_Center").getLocationInGround(s)),
                edge_m=_vec(mk.get("Glenoid_Edge").getLocationInGround(s)),
                humeral_head_humerus_m=_vec(mk.get("HumHead_Center").get_location()),
            ),
        }


def osim_custom_axes(joint, osim) -> np.ndarray:
    """The three rotation axes of a CustomJoint's SpatialTransform (unit rows)."""
    cj = osim.CustomJoint.safeDownCast(joint)
    if cj is None:
        raise ValueError(f"joint {joint.getName()} is not a CustomJoint")
    st = cj.getSpatialTransform()
    axes = np.array([_vec(st.getTransformAxis(i).getAxis()) for i in range(3)])
    return axes / np.linalg.norm(axes, axis=1, keepdims=True)


#: A length this far [m] from the muscle's median length is a failed wrap solution, not a seam
#: (real seams in the reference model move lengths by at most ~6 cm, failures by metres).
WRAP_FAILURE_M = 0.3


def repair_wrap_failures(model: OsimShoulder, axes: tuple, lengths: np.ndarray, arms: np.ndarray,
                         dirs: np.ndarray, nudge_rad: float = 1e-3, tries: int = 5) -> list[dict]:
    """Repair poses where OpenSim's wrapping failed (lengths metres off the muscle's median).

    OpenSim occasionally returns a wrapped path metres long near single poses (seen for
    Infraspinatus_I around shoulder_elv 144°, plane_elv −70…−60°). Such a sample is re-evaluated
    at poses nudged by ``nudge_rad`` (up to ``tries`` times); if OpenSim keeps failing there, it is
    replaced by the mean of its valid grid neighbours. In place; the repairs are returned for the
    table's metadata.
    """
    ref = np.median(lengths.reshape(-1, lengths.shape[-1]), axis=0)
    bad_mask = np.any(np.abs(lengths - ref) > WRAP_FAILURE_M, axis=-1)
    repairs = []
    rng = np.random.default_rng(1)
    for i, j, k in map(tuple, np.argwhere(bad_mask)):
        q = np.array([axes[0][i], axes[1][j], axes[2][k]])
        entry = {"pose_deg": np.degrees(q).round(3).tolist()}
        geo = model.valid_geometry(q, ref, rng, nudge_rad, tries, exact_first=False)
        if geo is not None:
            lengths[i, j, k], arms[i, j, k], dirs[i, j, k] = geo
            entry["method"] = "nudged OpenSim evaluation"
        else:
            nbrs = []
            for d in range(3):
                for step in (-1, 1):
                    idx = [i, j, k]
                    idx[d] += step
                    if 0 <= idx[d] < bad_mask.shape[d] and not bad_mask[tuple(idx)]:
                        nbrs.append(tuple(idx))
            if not nbrs:
                raise ValueError(f"OpenSim wrapping fails around pose {np.degrees(q)} deg; cannot build a table")
            for arr in (lengths, arms, dirs):
                arr[i, j, k] = np.mean([arr[n] for n in nbrs], axis=0)
            entry["method"] = f"mean of {len(nbrs)} valid grid neighbours"
        repairs.append(entry)
    return repairs


def grid_axes(step_deg: float, range_deg: Iterable[tuple[float, float]] = THESIS_RANGE_DEG) -> tuple:
    if not step_deg > 0:
        raise ValueError(f"step must be positive, got {step_deg}")
    axes = []
    for lo, hi in range_deg:
        count = round((hi - lo) / step_deg) + 1
        axes.append(np.radians(np.linspace(lo, hi, max(count, 2))))
    return tuple(axes)


def build_table(osim_path: str | os.PathLike, step_deg: float = 5.0,
                range_deg: Iterable[tuple[float, float]] = THESIS_RANGE_DEG,
                progress: bool = True) -> GeometryTable:
    """Sample ``osim_path`` on the grid and return the table (content hash filled in by table_io)."""
    from tqdm import tqdm

    model = OsimShoulder(osim_path)
    axes = grid_axes(step_deg, range_deg)
    shape = tuple(len(a) for a in axes)
    n = len(model.names)
    lengths = np.empty((*shape, n))
    arms = np.empty((*shape, n, 3))
    dirs = np.empty((*shape, n, 3))
    static = {**model.static_params(), **model.force_length_curves()}
    bar = tqdm(total=int(np.prod(shape)), desc="sampling poses", unit="pose", disable=not progress)
    for idx in np.ndindex(*shape):
        q = [axes[k][idx[k]] for k in range(3)]
        lengths[idx], arms[idx], dirs[idx] = model.geometry(q)
        bar.update()
    bar.close()
    repaired = repair_wrap_failures(model, axes, lengths, arms, dirs)
    rng = np.random.default_rng(0)
    lo, hi = np.array([a[0] for a in axes]), np.array([a[-1] for a in axes])
    check_q = lo + (hi - lo) * rng.random((6, 3))
    check_r = np.array([model.humerus_rotation(q) for q in check_q])
    check_g = np.array([model.gravity_torque(q) for q in check_q])
    meta = {
        "source_model": os.path.basename(model.path),
        "opensim_version": model.osim.GetVersion(),
        "built_utc": datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%dT%H:%M:%SZ"),
        "step_deg": step_deg,
        "range_deg": [list(r) for r in range_deg],
        "coordinates": list(COORDINATES),
        "frame": "OpenSim ground (scapula locked, so fixed to the scapula)",
        "repaired_wrap_failures": repaired,
        "provenance": f"sampled from {os.path.basename(model.path)} by `cuffguard muscles build-table`",
        "licence": "derived data: the source model's licence and attribution apply",
    }
    return GeometryTable(
        names=model.names, axes=axes, lengths=lengths, moment_arms=arms, directions=dirs,
        check_q=check_q, check_humerus_rotation=check_r, check_gravity_torque_nm=check_g,
        metadata=meta, **static,
    )


def with_force_length_curves(table: GeometryTable, osim_path: str | os.PathLike) -> GeometryTable:
    """``table`` with the force–length curves of ``osim_path`` added (same muscles, same order)."""
    import dataclasses

    model = OsimShoulder(osim_path)
    if model.names != table.names:
        raise ValueError("the model's muscles differ from the table's")
    meta = {k: v for k, v in table.metadata.items() if k not in ("content_hash", "format", "muscles", "grid_shape")}
    meta["force_length_curves"] = (f"Millard 2012 active and passive fibre force-length curves sampled with "
                                   f"OpenSim {model.osim.GetVersion()} every {CURVE_STEP} over {list(CURVE_RANGE)}")
    return dataclasses.replace(table, metadata=meta, **model.force_length_curves())
