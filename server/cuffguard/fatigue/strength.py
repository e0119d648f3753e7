"""Maximum shoulder torque T_max of one person (Jang et al. CHI 2017, "Estimating Maximum Shoulder
Torque" and "Exp. 1").

Indirect, from an isometric hold to failure (Jang Eq. 1), inverting Mathiassen & Åhsberg 1999:
ET = a·exp(−b·%MVC) with a = 40.609 **minutes**, b = 0.097, %MVC = 100·T/T_max, so

    T_max = −b·T_avg / ln(ET/a) × 100          (ET in minutes, T in N·m).

It needs 0 < ET < a (a hold longer than 40.6 min implies a load at or below 0 %MVC).

Direct, from a dynamometer force F_max [N] pushing up at the wrist of the horizontal arm:

    T_max,D = (m_UA + m_LA + m_H)·G·C + F_max·(L_UA + L_LA)

with C the distance shoulder → CoM of the straight arm [m] and G = 9.81 m/s².

No population default. When a person's T_max is unknown the edge refuses to guess: the population
strength figures at hand (e.g. mean static shoulder flexion torque of young adults) are measured
with the arm hanging (0° flexion), where the shoulder is far stronger relative to the load than in
Jang's horizontal posture, so %MVC computed from them would be understated.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from cuffguard.biomech.segments import ArmParams

#: Mathiassen & Åhsberg 1999: ET [min] = A·exp(−B·%MVC).
MATHIASSEN_A_MIN = 40.609
MATHIASSEN_B = 0.097
G = 9.81
#: Weights held in Jang's strength test [kg].
HOLD_WEIGHT_KG = {"male": 2.27, "female": 1.36}


def mathiassen_endurance_s(mvc_pct: ArrayLike, a_min: float = MATHIASSEN_A_MIN, b: float = MATHIASSEN_B):
    """Endurance time [s] of a horizontal-arm shoulder flexion hold at a load [%MVC]."""
    return 60.0 * a_min * np.exp(-b * np.asarray(mvc_pct, dtype=float))


def tmax_from_hold(
    t_avg_nm: float, endurance_s: float, a_min: float = MATHIASSEN_A_MIN, b: float = MATHIASSEN_B
) -> float:
    """Jang Eq. 1: T_max [N·m] from the mean shoulder torque [N·m] and endurance time [s] of a hold."""
    if not (math.isfinite(t_avg_nm) and t_avg_nm > 0.0):
        raise ValueError(f"mean hold torque must be positive, got {t_avg_nm!r} N·m")
    et_min = endurance_s / 60.0
    if not (math.isfinite(et_min) and 0.0 < et_min < a_min):
        raise ValueError(
            f"endurance time must lie in (0, {a_min * 60.0:.0f}) s for Mathiassen's curve "
            f"(a = {a_min} min), got {endurance_s!r} s"
        )
    return -b * t_avg_nm / math.log(et_min / a_min) * 100.0


def tmax_direct(fmax_n: float, arm: ArmParams) -> float:
    """T_max,D [N·m] from a dynamometer force [N] (Jang "Exp. 1"); a held weight is ignored."""
    if not (math.isfinite(fmax_n) and fmax_n >= 0.0):
        raise ValueError(f"dynamometer force must be ≥ 0, got {fmax_n!r} N")
    ua, la, hd = arm.upper_arm, arm.forearm, arm.hand
    m_hand = hd.mass_kg - arm.held_kg  # the hand segment carries a held weight; T_max,D is bare-armed
    masses = ua.mass_kg + la.mass_kg + m_hand
    moment = (
        ua.mass_kg * ua.com_from_proximal_m
        + la.mass_kg * (ua.length_m + la.com_from_proximal_m)
        + m_hand * (ua.length_m + la.length_m + hd.com_from_proximal_m)
    )
    c = moment / masses
    return masses * G * c + fmax_n * (ua.length_m + la.length_m)


def hold_mean_torque(t: ArrayLike, torque_nm: ArrayLike, start_s: float | None = None,
                     end_s: float | None = None) -> float:
    """Time-weighted mean torque [N·m] over [start_s, end_s] of a hold (default: all samples)."""
    t = np.asarray(t, dtype=float)
    tq = np.asarray(torque_nm, dtype=float)
    if t.ndim != 1 or tq.shape != t.shape or t.size < 2:
        raise ValueError("need at least two samples of equally long t and torque")
    lo = t[0] if start_s is None else start_s
    hi = t[-1] if end_s is None else end_s
    sel = (t >= lo) & (t <= hi)
    if sel.sum() < 2:
        raise ValueError(f"fewer than two samples between {lo} s and {hi} s")
    return float(np.trapezoid(tq[sel], t[sel]) / (t[sel][-1] - t[sel][0]))
