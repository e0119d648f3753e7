"""The adapter's options: validation and what they turn into."""

from __future__ import annotations

import numpy as np
import pytest

from cuffguard.adapters.kuka_sim import KukaSimConfig
from cuffguard.robotsim.config import PLACEMENTS, SimConfig


def test_defaults_are_the_simulators_default_placement() -> None:
    sim, default = KukaSimConfig(id="k").sim_config(), SimConfig()
    np.testing.assert_allclose(sim.gravity_base, default.gravity_base, atol=1e-9)
    np.testing.assert_allclose(sim.shoulder_pos, default.shoulder_pos, atol=1e-9)
    np.testing.assert_allclose(sim.shoulder_rot, default.shoulder_rot, atol=1e-9)
    assert KukaSimConfig(id="k").rate_hz == 200.0


def test_the_earlier_facing_placement_is_still_available() -> None:
    facing = PLACEMENTS["facing"]
    sim = KukaSimConfig(id="k", shoulder_pos="0.7,-0.55,0.35", shoulder_yaw_deg=0.0, mount_rpy_deg="0,0,0").sim_config()
    np.testing.assert_allclose(sim.gravity_base, [0, 0, -9.81], atol=1e-12)
    np.testing.assert_allclose(sim.shoulder_pos, facing.shoulder_pos)
    np.testing.assert_allclose(sim.shoulder_rot, facing.arrays()[0], atol=1e-12)


def test_tilted_mount_turns_gravity_in_the_base() -> None:
    sim = KukaSimConfig(id="k", mount_rpy_deg="0,90,0").sim_config()
    np.testing.assert_allclose(sim.gravity_base, [9.81, 0, 0], atol=1e-12)


def test_yawed_patient_rotates_the_shoulder_frame() -> None:
    rot = np.asarray(KukaSimConfig(id="k", shoulder_yaw_deg=90.0, mount_rpy_deg="0,0,0").sim_config().shoulder_rot)
    np.testing.assert_allclose(rot[:, 0], [0, -1, 0], atol=1e-12)  # anterior now along −y of the base
    np.testing.assert_allclose(rot[:, 1], [0, 0, 1], atol=1e-12)


@pytest.mark.parametrize("kwargs, match", [
    ({"patient": "joystick"}, "--patient"),
    ({"shoulder_pos": "1,2"}, "shoulder_pos"),
    ({"mount_rpy_deg": "a,b,c"}, "mount_rpy_deg"),
    ({"rate_hz": 0.0}, "rate_hz"),
])
def test_bad_options_are_rejected(kwargs: dict, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        KukaSimConfig(id="k", **kwargs)


def test_script_patient_is_checked_at_start_up(tmp_path) -> None:
    with pytest.raises(ValueError, match="cannot read"):
        KukaSimConfig(id="k", patient=f"script:{tmp_path / 'missing.csv'}")
    good = tmp_path / "ok.csv"
    good.write_text("t_s,pe_deg,se_deg,ar_deg\n0,30,45,10\n2,40,60,10\n", encoding="utf-8")
    assert KukaSimConfig(id="k", patient=f"script:{good}").patient.endswith("ok.csv")


def test_the_brace_mount_option_reaches_the_simulator_and_the_reported_set_up() -> None:
    from cuffguard.robotsim.simulator import brace_geometry

    # A placement with another brace mount than the default's: every option must reach the simulator.
    place = next(p for _, p in sorted(PLACEMENTS.items()) if p.tool() != SimConfig().tool)
    opts = KukaSimConfig(id="k", shoulder_pos=",".join(map(str, place.shoulder_pos)),
                         shoulder_yaw_deg=place.patient_yaw_deg, mount_rpy_deg=",".join(map(str, place.mount_rpy_deg)),
                         brace_mount=",".join(map(str, place.brace_mount)))
    sim = opts.sim_config()
    assert sim.tool == place.tool() and sim.tool != SimConfig().tool
    geom = brace_geometry(sim)  # what the adapter's info reports to the server
    np.testing.assert_allclose(geom.brace_in_flange_rot, sim.tool.brace_in_flange().rotation, atol=1e-12)
    np.testing.assert_allclose(geom.brace_in_flange_pos, sim.tool.brace_in_flange().translation, atol=1e-12)
    np.testing.assert_allclose(geom.brace_com_in_sensor, sim.tool.brace_com_in_sensor, atol=1e-12)
