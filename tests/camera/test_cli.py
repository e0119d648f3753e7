"""``cuffguard analyze skeleton``, ``fit``, ``strength`` and ``bench camera`` end to end."""

import json

import numpy as np
import pytest

from cuffguard.cli import main
from cuffguard.recordings.analysis_io import ANALYSIS_COLUMNS, read_analysis_csv
from cuffguard.recordings.ratings import write_ratings
from cuffguard.recordings.skeleton_io import write_skeleton_csv, write_skeleton_jsonl
from cuffguard.recordings.synthetic import pointing_protocol


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    d = tmp_path_factory.mktemp("cam")
    syn = pointing_protocol(duration_s=90.0, rate_hz=50.0, noise_m=0.003)
    rec = syn.recording
    rec.joints["SpineShoulder"][10] = np.nan  # one broken frame
    rec.joints["ElbowRight"][20] = rec.joints["ShoulderRight"][20]  # one collapsed (untracked) arm
    write_skeleton_csv(d / "rec.csv", rec)
    write_skeleton_jsonl(d / "rec.jsonl", rec)
    return d


def test_analyze_skeleton_writes_the_columns(recording, capsys):
    out = recording / "out.csv"
    code = main(["analyze", "skeleton", str(recording / "rec.csv"), "--tmax-nm", "55", "--mass-kg", "80",
                 "--out", str(out), "--no-progress"])
    assert code == 0
    header = out.read_text().splitlines()[0]
    assert header == ",".join(ANALYSIS_COLUMNS)
    cols = read_analysis_csv(out)
    assert cols["t_s"].size == 90 * 50 - 2
    assert np.allclose(cols["ma_pct"] + cols["mr_pct"] + cols["mf_pct"], 100.0, atol=1e-5)
    assert np.allclose(cols["mvc_pct"], 100 * cols["shoulder_torque_nm"] / 55, atol=1e-5)
    err = capsys.readouterr().err
    assert "2 skipped" in err and "T_max 55.0" in err


def test_analyze_jsonl_matches_csv_and_tmax_is_required(recording, capsys):
    a, b = recording / "a.csv", recording / "b.csv"
    assert main(["analyze", "skeleton", str(recording / "rec.csv"), "--out", str(a), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "--tmax-nm" in err and "arm hanging" in err and not a.exists()
    main(["analyze", "skeleton", str(recording / "rec.csv"), "--out", str(a), "--no-progress", "--tmax-nm", "50"])
    main(["analyze", "skeleton", str(recording / "rec.jsonl"), "--out", str(b), "--no-progress", "--tmax-nm", "50"])
    ca, cb = read_analysis_csv(a), read_analysis_csv(b)
    assert np.allclose(ca["mf_pct"], cb["mf_pct"], atol=1e-4)


def test_analyze_with_z_up_matches_y_up(tmp_path):
    from cuffguard.recordings.skeleton_io import SkeletonRecording

    syn = pointing_protocol(duration_s=10.0, rate_hz=50.0)
    rot = np.array([[1, 0, 0], [0, 0, -1], [0, 1, 0]])  # recording y → z
    zup = SkeletonRecording(syn.recording.t, {k: v @ rot.T for k, v in syn.recording.joints.items()})
    write_skeleton_csv(tmp_path / "y.csv", syn.recording)
    write_skeleton_csv(tmp_path / "z.csv", zup)
    for name, extra in (("y", []), ("z", ["--up", "z"])):
        main(["analyze", "skeleton", str(tmp_path / f"{name}.csv"), "--tmax-nm", "50", "--no-progress",
              "--out", str(tmp_path / f"{name}-out.csv"), *extra])
    a, b = read_analysis_csv(tmp_path / "y-out.csv"), read_analysis_csv(tmp_path / "z-out.csv")
    assert np.allclose(a["shoulder_torque_nm"], b["shoulder_torque_nm"], atol=1e-4)


def test_analyze_missing_joint_is_a_usage_error(tmp_path, capsys):
    p = tmp_path / "bad.csv"
    p.write_text("t,ShoulderRight_x,ShoulderRight_y,ShoulderRight_z\n0,0,0,0\n")
    assert main(["analyze", "skeleton", str(p), "--tmax-nm", "50"]) == 2
    assert "ElbowRight" in capsys.readouterr().err


def test_fit_and_strength_commands(recording, capsys):
    out = recording / "fit.csv"
    main(["analyze", "skeleton", str(recording / "rec.csv"), "--tmax-nm", "50", "--out", str(out), "--no-progress"])
    cols = read_analysis_csv(out)
    rt = np.arange(20.0, 90.0, 20.0)
    write_ratings(recording / "ratings.csv", rt, 0.0875 * np.interp(rt, cols["t_s"], cols["mf_pct"]))
    capsys.readouterr()
    assert main(["fit", "--session", str(out), str(recording / "ratings.csv"), "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert res["rmse_borg"] < 0.05 and res["sessions"] == 1
    assert main(["strength", "hold", "--tavg-nm", "10", "--endurance-s", "300", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["mvc_pct"] == pytest.approx(21.59, abs=0.01)
    assert main(["strength", "hold", "--tavg-nm", "10", "--endurance-s", "3000"]) == 2
    assert main(["strength", "dynamometer", "--fmax-n", "60", "--mass-kg", "70", "--upper-arm-m", "0.3",
                 "--forearm-m", "0.25", "--hand-m", "0.18", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["tmax_d_nm"] > 60 * 0.55


def test_bench_camera_runs(capsys):
    assert main(["bench", "camera", "--duration-s", "5", "--repeats", "1", "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert res["frames"] == 250 and res["frames_per_s"] > 0


def test_strength_hold_defaults_to_jangs_weight_and_says_so(tmp_path, capsys):
    from cuffguard.recordings.synthetic import Body, isometric_hold

    body = Body(upper_arm_m=0.30, forearm_m=0.25, hand_m=0.18)
    write_skeleton_csv(tmp_path / "hold.csv", isometric_hold(20.0, 30.0, body, elbow_flexion_deg=0.0).recording)
    lengths = ["--upper-arm-m", "0.30", "--forearm-m", "0.25", "--hand-m", "0.18", "--mass-kg", "62"]
    results = {}
    for sex, extra in (("female", []), ("male", []), ("female", ["--held-kg", "0"])):
        assert main(["strength", "hold", "--skeleton", str(tmp_path / "hold.csv"), "--sex", sex,
                     "--endurance-s", "120", "--json", *lengths, *extra]) == 0
        captured = capsys.readouterr()
        results[(sex, bool(extra))] = json.loads(captured.out)
        assert ("held weight" in captured.err) == (not extra)
    assert results[("female", False)]["held_kg"] == 1.36 and results[("male", False)]["held_kg"] == 2.27
    assert results[("female", True)]["held_kg"] == 0.0
    # the weight at 0.30 + 0.25 + 0.3427·0.18 m from the shoulder adds its moment to T_avg
    extra_moment = 9.80655 * 1.36 * (0.55 + 0.3427 * 0.18)
    assert results[("female", False)]["tavg_nm"] - results[("female", True)]["tavg_nm"] == pytest.approx(
        extra_moment, rel=1e-6)


def test_analyze_reports_ce_per_rating_period(recording, tmp_path):
    write_ratings(tmp_path / "r.csv", np.array([20.0, 40.0, 60.0]), np.array([1.0, 2.0, 3.0]))
    out, periods = tmp_path / "o.csv", tmp_path / "p.csv"
    assert main(["analyze", "skeleton", str(recording / "rec.csv"), "--tmax-nm", "20", "--out", str(out),
                 "--ratings", str(tmp_path / "r.csv"), "--periods-out", str(periods), "--no-progress"]) == 0
    cols, table = read_analysis_csv(out), np.genfromtxt(periods, delimiter=",", names=True)
    assert table["rating_t_s"].tolist() == [20.0, 40.0, 60.0] and table["borg"].tolist() == [1.0, 2.0, 3.0]
    second = (cols["t_s"] > 20.0) & (cols["t_s"] <= 40.0)
    assert table["ce_mean_pct"][1] == pytest.approx(cols["ce_pct"][second].mean(), rel=1e-5)
    assert table["borg_from_ce"] == pytest.approx(0.1 * table["ce_mean_pct"])
