"""Body-segment parameters of the arm after De Leva (1996), combined as Jang et al. (CHI 2017) do.

Source of the fractions: De Leva P., "Adjustments to Zatsiorsky-Seluyanov's segment inertia
parameters", J. Biomech. 29(9):1223-1230, 1996, Table 4 (male and female columns):

========== ======= ======= ========= ========= ========= =====================
segment    sex     mass %  CoM %     r_sag %   r_trans % r_long %  endpoints
========== ======= ======= ========= ========= ========= =====================
upper arm  male    2.71    57.72     28.5      26.9      15.8      SJC - EJC
forearm    male    1.62    45.74     27.6      26.5      12.1      EJC - WJC
hand       male    0.61    79.00     62.8      51.3      40.1      WJC - MET3
upper arm  female  2.55    57.54     27.8      26.0      14.8      SJC - EJC
forearm    female  1.38    45.59     26.1      25.7       9.4      EJC - WJC
hand       female  0.56    74.74     53.1      45.4      33.5      WJC - MET3
========== ======= ======= ========= ========= ========= =====================

Mass % is of total body mass; CoM % and radii of gyration % are of the segment length, the CoM
measured from the proximal end. A segment of length L [m] in a body of mass M [kg] has mass
m = M·mass%, CoM at L·CoM% from the proximal joint and principal moments I = m·(L·r%)² [kg·m²]
about its CoM (sagittal, transverse, longitudinal axes; Jang's x, y, z).

Jang 2017, Appendix ("Kinematic Analysis" and "Newton-Euler Inverse Dynamics"), Table 3:

* link 3 (upper arm) has its frame at the elbow with y3 pointing to the shoulder:
  d_UA = L_UA·(1 − L̄_UA) along +y3, inertia diag(I_x, I_z, I_y) in frame 3 (x3 sagittal axis,
  y3 longitudinal, z3 transverse).
* link 4 (forearm + hand as one body) has its frame at the wrist with x4 pointing from the elbow
  to the wrist: d_LA = −L_LA·(1 − L̄_LA), d_H = +L_H·L̄_H along x4, and
  m4 = m_LA + m_H, d4 = (d_LA·m_LA + d_H·m_H)/(m_LA + m_H).

Hand measured to the fingertip. Jang measured the hand from the wrist to the tip of the third
finger, and Jang et al.'s reference implementation (CHI 2017 code release) uses De Leva's hand
parameters for that length (wrist → dactylion, De Leva 1996 Table 4, "hand (DAC)" column): CoM
36.24 % (male) / 34.27 % (female) of the hand length from the wrist; radii of gyration
(sagittal, transverse, longitudinal) 28.8 / 23.5 / 18.4 % (male), 24.4 / 20.8 / 15.4 % (female);
masses as above. This is the default (``hand_to="fingertip"``); ``hand_to="met3"`` gives the
MET3 row above for a hand measured to the knuckle.

Choices where the paper is ambiguous (each is tested in ``tests/camera/test_segments.py``):

1. The printed denominator of d4, ``m_LA + d_H·m_H``, is a typo for ``m_LA + m_H`` (a mass-weighted
   mean must divide by the total mass) — as the reference implementation computes it.
2. The printed combination puts the parallel-axis terms m(d4 − d)² on I_4y and I_4z and none on
   I_4x, while Table 3 maps I_4z onto x4, the longitudinal axis. Offsets along the long axis cannot
   change the moment about that axis, so we add the parallel-axis terms to the two transverse axes
   (sagittal → y4, transverse → z4) and sum the longitudinal moments plainly (→ x4). This only
   affects the dynamic part of the torque; the static part depends on masses and CoMs alone.
3. A held weight (Jang's strength test: 2.27 kg male, 1.36 kg female) is added to the hand's mass
   before link 4's CoM and inertia are formed, as the reference implementation does: the hand
   segment carries m_H + m_held at the hand CoM, with its radii of gyration applied to that mass.
   (Only the inertial terms could tell this from a point mass, and they vanish in a static hold.)
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import NDArray

Sex = Literal["male", "female"]
SegmentName = Literal["upper_arm", "forearm", "hand"]


@dataclass(frozen=True)
class SegmentFractions:
    """De Leva 1996 Table 4 row: fractions (0–1) of body mass and of segment length."""

    mass: float
    com: float
    r_sagittal: float
    r_transverse: float
    r_longitudinal: float


#: De Leva 1996, Table 4 (see module docstring), as fractions.
DE_LEVA_1996: dict[tuple[str, str], SegmentFractions] = {
    ("male", "upper_arm"): SegmentFractions(0.0271, 0.5772, 0.285, 0.269, 0.158),
    ("male", "forearm"): SegmentFractions(0.0162, 0.4574, 0.276, 0.265, 0.121),
    ("male", "hand"): SegmentFractions(0.0061, 0.7900, 0.628, 0.513, 0.401),
    ("female", "upper_arm"): SegmentFractions(0.0255, 0.5754, 0.278, 0.260, 0.148),
    ("female", "forearm"): SegmentFractions(0.0138, 0.4559, 0.261, 0.257, 0.094),
    ("female", "hand"): SegmentFractions(0.0056, 0.7474, 0.531, 0.454, 0.335),
}

#: De Leva 1996 Table 4, hand from the wrist to the tip of the 3rd finger (dactylion), the
#: parameters Jang et al.'s reference implementation (CHI 2017 code release) uses.
DE_LEVA_1996_HAND_FINGERTIP: dict[str, SegmentFractions] = {
    "male": SegmentFractions(0.0061, 0.3624, 0.288, 0.235, 0.184),
    "female": SegmentFractions(0.0056, 0.3427, 0.244, 0.208, 0.154),
}

HandTo = Literal["fingertip", "met3"]


@dataclass(frozen=True)
class Segment:
    """One segment: mass [kg], length [m], CoM from the proximal joint [m], principal moments about
    the CoM [kg·m²] as (sagittal, transverse, longitudinal)."""

    mass_kg: float
    length_m: float
    com_from_proximal_m: float
    inertia_com: tuple[float, float, float]


@dataclass(frozen=True)
class ArmParams:
    """Inertial parameters of Jang's links 3 and 4 (Table 3), in the links' own frames.

    ``link3_com`` is in frame 3 (origin at the elbow), ``link4_com`` in frame 4 (origin at the
    wrist); inertias are diagonal about the CoM in those frames. Lengths in metres.
    """

    upper_arm: Segment
    forearm: Segment
    hand: Segment
    held_kg: float
    link3_mass: float
    link3_com: tuple[float, float, float]
    link3_inertia: tuple[float, float, float]
    link4_mass: float
    link4_com: tuple[float, float, float]
    link4_inertia: tuple[float, float, float]

    @property
    def upper_arm_m(self) -> float:
        return self.upper_arm.length_m

    @property
    def forearm_m(self) -> float:
        return self.forearm.length_m

    @property
    def total_mass_kg(self) -> float:
        """Mass of the moving arm including a held weight [kg]."""
        return self.link3_mass + self.link4_mass

    def straight_arm_com_m(self) -> float:
        """Distance shoulder → CoM of the whole arm (and held weight) when the elbow is straight [m].

        This is Jang's C in T_max,D (section "Exp. 1"); the held weight counts only if present
        (it is part of ``hand``).
        """
        lua = self.upper_arm_m
        along = self.link3_mass * self.upper_arm.com_from_proximal_m + self.link4_mass * (
            lua + self.forearm_m + self.link4_com[0]
        )
        return along / self.total_mass_kg


def _check_positive(name: str, value: float) -> None:
    if not np.isfinite(value) or value <= 0.0:
        raise ValueError(f"{name} must be a positive finite number, got {value!r}")


def fractions(sex: str, segment: str, hand_to: HandTo = "fingertip") -> SegmentFractions:
    """The De Leva 1996 Table 4 row for ``sex`` ("male"/"female") and ``segment``; the hand's row
    depends on where its length is measured to (``hand_to``: "fingertip" or "met3")."""
    if hand_to not in ("fingertip", "met3"):
        raise ValueError(f"hand_to must be 'fingertip' or 'met3', got {hand_to!r}")
    try:
        if segment == "hand" and hand_to == "fingertip":
            return DE_LEVA_1996_HAND_FINGERTIP[sex]
        return DE_LEVA_1996[(sex, segment)]
    except KeyError:
        raise ValueError(
            f"no De Leva parameters for sex={sex!r}, segment={segment!r}; "
            "sex is 'male' or 'female', segment 'upper_arm', 'forearm' or 'hand'"
        ) from None


def segment(sex: str, name: str, body_mass_kg: float, length_m: float, hand_to: HandTo = "fingertip",
            added_kg: float = 0.0) -> Segment:
    """Mass, CoM distance and principal inertia of one segment (De Leva 1996, Table 4); ``added_kg``
    is added to the segment's mass before its inertia is formed (a held weight, for the hand)."""
    _check_positive("body_mass_kg", body_mass_kg)
    _check_positive(f"{name} length_m", length_m)
    f = fractions(sex, name, hand_to)
    mass = body_mass_kg * f.mass + added_kg
    inertia = tuple(mass * (length_m * r) ** 2 for r in (f.r_sagittal, f.r_transverse, f.r_longitudinal))
    return Segment(mass, length_m, length_m * f.com, inertia)  # type: ignore[arg-type]


def arm_params(
    sex: str,
    body_mass_kg: float,
    upper_arm_m: float,
    forearm_m: float,
    hand_m: float,
    held_kg: float = 0.0,
    hand_to: HandTo = "fingertip",
) -> ArmParams:
    """Links 3 and 4 of Jang's Table 3 from body mass and measured segment lengths; ``hand`` of the
    result includes the held weight (choice 3 of the module docstring)."""
    if not np.isfinite(held_kg) or held_kg < 0.0:
        raise ValueError(f"held_kg must be ≥ 0, got {held_kg!r}")
    ua = segment(sex, "upper_arm", body_mass_kg, upper_arm_m)
    la = segment(sex, "forearm", body_mass_kg, forearm_m)
    hd = segment(sex, "hand", body_mass_kg, hand_m, hand_to, added_kg=float(held_kg))

    # Link 3: frame at the elbow, +y3 towards the shoulder (Table 3, S3 = [0, d_UA, 0]).
    d_ua = upper_arm_m - ua.com_from_proximal_m
    i_sag, i_trans, i_long = ua.inertia_com
    link3_inertia = (i_sag, i_long, i_trans)  # Table 3: diag(I_UAx, I_UAz, I_UAy)

    # Link 4: frame at the wrist, +x4 from the elbow to the wrist (Table 3, S4 = [d4, 0, 0]).
    d_la = -(forearm_m - la.com_from_proximal_m)
    d_h = hd.com_from_proximal_m
    m4 = la.mass_kg + hd.mass_kg
    d4 = (d_la * la.mass_kg + d_h * hd.mass_kg) / m4
    shift = la.mass_kg * (d4 - d_la) ** 2 + hd.mass_kg * (d4 - d_h) ** 2
    long4 = la.inertia_com[2] + hd.inertia_com[2]
    sag4 = la.inertia_com[0] + hd.inertia_com[0] + shift
    trans4 = la.inertia_com[1] + hd.inertia_com[1] + shift
    return ArmParams(
        upper_arm=ua,
        forearm=la,
        hand=hd,
        held_kg=float(held_kg),
        link3_mass=ua.mass_kg,
        link3_com=(0.0, d_ua, 0.0),
        link3_inertia=link3_inertia,
        link4_mass=m4,
        link4_com=(d4, 0.0, 0.0),
        link4_inertia=(long4, sag4, trans4),  # x4 long, y4 sagittal, z4 transverse
    )


def inertia_matrix(diag: tuple[float, float, float]) -> NDArray[np.float64]:
    """3×3 diagonal inertia tensor [kg·m²] from its principal moments."""
    return np.diag(np.asarray(diag, dtype=float))
