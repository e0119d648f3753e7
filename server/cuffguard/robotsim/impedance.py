"""Cartesian impedance at the brace + gravity compensation of the robot + null-space posture.

Control law (Hogan 1985 impedance control; null-space projection after Khatib 1987, here with the
damped pseudo-inverse J⁺ = Jᵀ(JJᵀ + λI)⁻¹):

    F   = K·e − D·(J·q̇),      e = (p_d − p, log(R_d·Rᵀ))         [N, N·m; world-aligned axes]
    τ   = Jᵀ·F + g_robot(q) + (I − Jᵀ·J⁺ᵀ)·τ_0 + τ_lim               [N·m]
    τ_0 = K_ns·(q_rest − q) − D_ns·q̇ on joints 5 and 7 (rest 0), −D_ns·q̇ on the others
    τ_lim = −k_lim·(|q| − q_soft)·sign(q) − d_lim·q̇ for joints past q_soft = q_max − margin

g_robot contains the robot links only: like the thesis's set-up (Engbers 2025, Sec. II-D), the F/T
sensor, the brace and the patient's arm are *not* compensated. τ is saturated at the datasheet
torques. The setpoint (p_d, R_d) trails the measured shoulder angles with a dead band and is clamped
to the range of motion (:class:`SetpointTracker`), so the patient moves the robot along easily and
the robot resists leaving the ROM with its stiffness.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from cuffguard.robotsim.iiwa import N_JOINTS, Q_LIMIT, TAU_LIMIT

MAX_STIFFNESS = np.array([5000.0, 5000.0, 5000.0, 300.0, 300.0, 300.0])
MAX_DAMPING = np.array([200.0, 200.0, 200.0, 20.0, 20.0, 20.0])


def check_gains(stiffness: ArrayLike, damping: ArrayLike) -> tuple[NDArray, NDArray]:
    """Validate 6 stiffnesses (N/m ×3, N·m/rad ×3) and 6 dampings (N·s/m ×3, N·m·s/rad ×3)."""
    k = np.asarray(stiffness, dtype=float).reshape(-1)
    d = np.asarray(damping, dtype=float).reshape(-1)
    if k.shape != (6,) or d.shape != (6,) or not (np.all(np.isfinite(k)) and np.all(np.isfinite(d))):
        raise ValueError("stiffness and damping must be 6 finite numbers each")
    if np.any(k < 0) or np.any(k > MAX_STIFFNESS):
        raise ValueError(f"stiffness must be in [0, {MAX_STIFFNESS.tolist()}], got {k.tolist()}")
    if np.any(d < 0) or np.any(d > MAX_DAMPING):
        raise ValueError(f"damping must be in [0, {MAX_DAMPING.tolist()}], got {d.tolist()}")
    return k, d


@dataclass(frozen=True)
class NullSpaceGains:
    k_posture: float = 8.0         # joints 5 and 7 towards 0 [N·m/rad]
    d_joint: float = 1.0           # joint damping in the null space [N·m·s/rad]
    soft_margin_rad: float = np.radians(12.0)
    k_limit: float = 150.0         # [N·m/rad] past the soft limit
    d_limit: float = 5.0           # [N·m·s/rad] past the soft limit
    damping_lambda: float = 1e-3   # pseudo-inverse regularisation

    @functools.cached_property
    def posture_stiffness(self) -> NDArray:
        """Per-joint posture stiffness of τ_0 (joints 5 and 7 only) [N·m/rad]."""
        k = np.zeros(N_JOINTS)
        k[[4, 6]] = self.k_posture
        return k

    @functools.cached_property
    def soft_limit(self) -> NDArray:
        return Q_LIMIT - self.soft_margin_rad


def null_projector(jac: NDArray, damping_lambda: float) -> NDArray:
    """N = I − Jᵀ(JJᵀ + λI)⁻¹J (7×7): torques through N do not act at the brace (to O(λ))."""
    jjt = jac @ jac.T
    jjt[np.diag_indices(6)] += damping_lambda
    return np.eye(jac.shape[1]) - jac.T @ np.linalg.solve(jjt, jac)


def impedance_torque(q: NDArray, qd: NDArray, jac: NDArray, pos: NDArray, rot: NDArray,
                     pos_d: NDArray, rot_d: NDArray, stiffness: NDArray, damping: NDArray,
                     gravity: NDArray, ns: NullSpaceGains, null: NDArray | None = None,
                     near_limits: bool = True) -> NDArray:
    """Joint torques [N·m] of the law in the module docstring (``jac``: 6×7, world-aligned at the brace).

    ``null`` is the projector of :func:`null_projector` (recomputed here if not given; the simulator
    refreshes it at 200 Hz because the 1-D null space turns slowly). ``near_limits=False`` skips the
    soft-limit term when the caller knows no joint is inside the soft band."""
    if null is None:
        null = null_projector(jac, ns.damping_lambda)
    err = np.concatenate((pos_d - pos, pin.log3(rot_d @ rot.T)))
    tau0 = ns.posture_stiffness * q
    tau0 += ns.d_joint * qd
    tau = jac.T @ (stiffness * err - damping * (jac @ qd)) + gravity - null @ tau0
    over = np.abs(q) - ns.soft_limit if near_limits else None
    if over is not None and over.max() > 0.0:
        over = np.maximum(over, 0.0)
        tau -= ns.k_limit * over * np.sign(q) + ns.d_limit * np.sign(over) * qd
    return np.minimum(np.maximum(tau, -TAU_LIMIT), TAU_LIMIT)


class SetpointTracker:
    """Shoulder-angle setpoint θ_d [rad]: trails the measurement with a dead band, clamped to the ROM."""

    def __init__(self, deadband_rad: float = np.radians(3.0)) -> None:
        if deadband_rad < 0:
            raise ValueError(f"deadband must be >= 0, got {deadband_rad}")
        self.deadband = deadband_rad
        self.theta_d: NDArray | None = None
        self.rom: NDArray | None = None  # (3, 2) [[lo, hi] × (pe, se, ar)]

    def set_rom(self, rom: NDArray | None) -> None:
        if rom is not None:
            r = np.asarray(rom, dtype=float).reshape(3, 2)
            if not np.all(np.isfinite(r)) or np.any(r[:, 0] >= r[:, 1]):
                raise ValueError(f"ROM must be [[lo, hi] × 3] with lo < hi [rad], got {r.tolist()}")
            rom = r
        self.rom = rom

    def update(self, theta: NDArray, follow: bool) -> bool:
        """Move θ_d after ``theta`` (if ``follow``); returns True when θ_d changed."""
        if self.theta_d is None:
            self.theta_d = np.asarray(theta, dtype=float).copy()
            changed = True
        elif follow:
            diff = np.asarray(theta) - self.theta_d
            diff[0] = (diff[0] + np.pi) % (2 * np.pi) - np.pi
            diff[2] = (diff[2] + np.pi) % (2 * np.pi) - np.pi
            excess = np.abs(diff) - self.deadband
            changed = bool(np.any(excess > 0))
            if changed:
                self.theta_d = self.theta_d + np.where(excess > 0, np.sign(diff) * excess, 0.0)
        else:
            changed = False
        if self.rom is not None:
            clamped = np.clip(self.theta_d, self.rom[:, 0], self.rom[:, 1])
            changed = changed or bool(np.any(clamped != self.theta_d))
            self.theta_d = clamped
        return changed

    def rom_margin(self, theta: NDArray) -> float:
        """Signed distance of ``theta`` to the nearest ROM bound [rad] (negative = outside); inf if none."""
        if self.rom is None:
            return float("inf")
        t = np.asarray(theta)
        return float(np.min(np.minimum(t - self.rom[:, 0], self.rom[:, 1] - t)))


__all__ = ["N_JOINTS", "NullSpaceGains", "SetpointTracker", "check_gains", "impedance_torque", "null_projector"]
