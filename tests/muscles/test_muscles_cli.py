"""``cuffguard muscles moment-arms|solve`` JSON output from the committed table."""

from __future__ import annotations

import json

import pytest

from cuffguard.cli import main


def _json(capsys, argv: list[str]) -> tuple[int, dict]:
    code = main(argv)
    return code, json.loads(capsys.readouterr().out)


def test_moment_arms_json(capsys, table) -> None:
    code, out = _json(capsys, ["muscles", "moment-arms", "--pe", "20", "--se", "60", "--ar", "10", "--json"])
    assert code == 0 and not out["clamped"]
    assert list(out["muscles"]) == list(table.names)
    infra = out["muscles"]["Infraspinatus_I"]
    assert 0.05 < infra["length_m"] < 0.4
    assert set(infra["moment_arm_m"]) == {"plane_elv", "shoulder_elv", "axial_rot"}
    _, out = _json(capsys, ["muscles", "moment-arms", "--pe", "120", "--se", "60", "--ar", "10", "--json"])
    assert out["clamped"]


def test_solve_json(capsys) -> None:
    code, out = _json(capsys, ["muscles", "solve", "--pe", "20", "--se", "60", "--ar", "10",
                               "--vel", "10,0,0", "--wrench", "0,-5,0,0,0,0", "--json"])
    assert code == 0 and out["ok"] and out["status"] == "solved"
    assert len(out["activations"]) == 22 and all(0 <= a <= 1 for a in out["activations"].values())
    assert out["cone_margin_deg"] >= -0.05
    assert out["reaction_angle_deg"] <= out["cone_half_angle_deg"] + 0.05


def test_solve_rejects_bad_wrench(capsys) -> None:
    assert main(["muscles", "solve", "--pe", "0", "--se", "30", "--ar", "0", "--wrench", "1,2"]) == 2
    assert "--wrench" in capsys.readouterr().err


def test_build_table_needs_a_model(capsys, tmp_path) -> None:
    pytest.importorskip("opensim", reason="build-table needs the optional opensim extra")
    assert main(["muscles", "build-table", "--osim", str(tmp_path / "none.osim"), "--out", str(tmp_path / "t")]) == 2
    assert "no such model" in capsys.readouterr().err


@pytest.mark.parametrize("qp", ["daqp", "osqp"])
def test_bench_muscles_reports_the_keys_the_issue_checks(capsys, qp) -> None:
    # Speed is not asserted (the benchmark's job); the keys, the solver and the failure count are.
    code, out = _json(capsys, ["bench", "muscles", "--steps", "20", "--repeats", "3", "--opensim-poses", "0",
                               "--qp", qp, "--json"])
    assert code == 0
    for key in ("step_us_median", "step_us_p99", "step_cpu_us_median", "step_cpu_us_p99", "load_avg_1min",
                "step_us_median_all", "step_us_p99_all"):
        assert out[key] > 0
    # The headline is the fastest of the repeats (the machine's speed varies), every repeat listed.
    assert len(out["step_us_median_repeats"]) == 3 and out["repeats"] == 3
    assert out["step_us_median"] == min(out["step_us_median_repeats"])
    assert out["step_us_median"] <= out["step_us_median_all"] + 0.1  # to the reported rounding
    assert out["qp_solver"] == qp and out["failed_steps"] == 0 and out["steps"] == 20
    assert out["stability"] and out["passive"] and out["cone"] == "mid"
