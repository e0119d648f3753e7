"""De Leva 1996 segment parameters and Jang's link-4 combination (segments.py)."""

import math

import pytest

from cuffguard.biomech.segments import DE_LEVA_1996, arm_params, segment


def test_de_leva_table_values_male_upper_arm():
    f = DE_LEVA_1996[("male", "upper_arm")]
    assert (f.mass, f.com, f.r_sagittal, f.r_transverse, f.r_longitudinal) == (0.0271, 0.5772, 0.285, 0.269, 0.158)


def test_segment_mass_com_inertia():
    s = segment("female", "forearm", 60.0, 0.24)
    assert s.mass_kg == pytest.approx(60 * 0.0138)
    assert s.com_from_proximal_m == pytest.approx(0.24 * 0.4559)
    assert s.inertia_com[2] == pytest.approx(s.mass_kg * (0.24 * 0.094) ** 2)


def test_link4_combination_is_mass_weighted_and_parallel_axis_on_transverse_axes():
    p = arm_params("male", 80.0, 0.33, 0.26, 0.19, held_kg=2.27)
    la, hd = p.forearm, p.hand
    d_la, d_h = -(0.26 - la.com_from_proximal_m), hd.com_from_proximal_m
    assert hd.mass_kg == pytest.approx(80.0 * 0.0061 + 2.27)  # held weight added to the hand
    m4 = la.mass_kg + hd.mass_kg
    d4 = (d_la * la.mass_kg + d_h * hd.mass_kg) / m4
    assert p.link4_mass == pytest.approx(m4)
    assert p.link4_com == pytest.approx((d4, 0.0, 0.0))
    shift = la.mass_kg * (d4 - d_la) ** 2 + hd.mass_kg * (d4 - d_h) ** 2
    long4, sag4, trans4 = p.link4_inertia
    assert long4 == pytest.approx(la.inertia_com[2] + hd.inertia_com[2])  # no offset term about x4
    assert sag4 == pytest.approx(la.inertia_com[0] + hd.inertia_com[0] + shift)
    assert trans4 == pytest.approx(la.inertia_com[1] + hd.inertia_com[1] + shift)


@pytest.mark.parametrize("sex,com,radii", [("male", 0.3624, (0.288, 0.235, 0.184)),
                                           ("female", 0.3427, (0.244, 0.208, 0.154))])
def test_hand_measured_to_the_fingertip_is_the_default(sex, com, radii):
    # Jang et al.'s reference implementation: De Leva's hand to the dactylion.
    hd = segment(sex, "hand", 70.0, 0.19)
    assert hd.com_from_proximal_m == pytest.approx(0.19 * com)
    assert hd.inertia_com == pytest.approx(tuple(hd.mass_kg * (0.19 * r) ** 2 for r in radii))
    met3 = segment(sex, "hand", 70.0, 0.19, hand_to="met3")
    assert met3.com_from_proximal_m == pytest.approx(0.19 * DE_LEVA_1996[(sex, "hand")].com)
    assert met3.mass_kg == hd.mass_kg
    with pytest.raises(ValueError, match="hand_to"):
        segment(sex, "hand", 70.0, 0.19, hand_to="palm")


def test_link3_frame_at_elbow_pointing_to_shoulder():
    p = arm_params("male", 75.0, 0.30, 0.25, 0.18)
    assert p.link3_com[1] == pytest.approx(0.30 * (1 - 0.5772))
    # Table 3: diag(I_UAx, I_UAz, I_UAy) — longitudinal moment on y3.
    assert p.link3_inertia[1] == pytest.approx(p.upper_arm.inertia_com[2])


def test_straight_arm_com():
    p = arm_params("male", 75.0, 0.30, 0.25, 0.18)
    ua, la, hd = p.upper_arm, p.forearm, p.hand
    expected = (ua.mass_kg * ua.com_from_proximal_m + la.mass_kg * (0.30 + la.com_from_proximal_m)
                + hd.mass_kg * (0.55 + hd.com_from_proximal_m)) / (ua.mass_kg + la.mass_kg + hd.mass_kg)
    assert p.straight_arm_com_m() == pytest.approx(expected)


@pytest.mark.parametrize("kwargs", [
    dict(sex="other"), dict(body_mass_kg=-1.0), dict(upper_arm_m=0.0), dict(held_kg=-0.5),
    dict(forearm_m=math.nan),
])
def test_bad_input_raises(kwargs):
    base = dict(sex="male", body_mass_kg=75.0, upper_arm_m=0.3, forearm_m=0.25, hand_m=0.18, held_kg=0.0)
    base.update(kwargs)
    with pytest.raises(ValueError):
        arm_params(**base)
