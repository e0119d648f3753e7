"""``cuffguard fit``: per-person TCM rates F and R from Borg ratings (Jang 2017 "Model Fitting")."""

from __future__ import annotations

import argparse
import json

ORDER = 42


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "fit", help="fit TCM F and R to Borg ratings",
        description="Fit the three-compartment model's F and R (bounded, RMSE of 0.0875·M_F against "
                    "the ratings, Jang et al. CHI 2017) over one or more sessions; each session is an "
                    "output of 'cuffguard analyze skeleton' plus a ratings CSV (t_s,borg).")
    p.add_argument("--session", nargs=2, action="append", metavar=("ANALYSIS.csv", "RATINGS.csv"),
                   required=True, help="one session (repeat for several)")
    p.add_argument("--loo", action="store_true", help="also run leave-one-out cross-validation over sessions")
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from cuffguard.cli import UsageError
    from cuffguard.fatigue.fit import Session, fit_fr, leave_one_out
    from cuffguard.recordings.analysis_io import read_analysis_csv
    from cuffguard.recordings.ratings import read_ratings
    from cuffguard.recordings.skeleton_io import RecordingError

    sessions = []
    try:
        for analysis, ratings in args.session:
            cols = read_analysis_csv(analysis)
            rt, rb = read_ratings(ratings)
            sessions.append(Session.of(cols["t_s"], cols["mvc_pct"], rt, rb))
    except (RecordingError, OSError, ValueError) as exc:
        raise UsageError(str(exc)) from None
    res = fit_fr(sessions)
    out: dict[str, object] = {"F": res.F, "R": res.R, "rmse_borg": res.rmse, "sessions": len(sessions),
                              "evaluations": res.evaluations}
    folds: list[dict[str, float]] = []
    if args.loo:
        if len(sessions) < 2:
            raise UsageError("--loo needs at least two --session pairs")
        folds = [{"left_out": f.left_out, "F": f.F, "R": f.R, "train_rmse": f.train_rmse,
                  "test_rmse": f.test_rmse} for f in leave_one_out(sessions)]
        out["loo"] = folds
    if args.json:
        print(json.dumps(out, indent=2))
    else:
        print(f"F = {res.F:.5f} 1/s, R = {res.R:.5f} 1/s, RMSE = {res.rmse:.3f} Borg over {len(sessions)} session(s)")
        for f in folds:
            print(f"  leave out {f['left_out']}: F = {f['F']:.5f}, R = {f['R']:.5f}, "
                  f"train RMSE {f['train_rmse']:.3f}, test RMSE {f['test_rmse']:.3f}")
    return 0
