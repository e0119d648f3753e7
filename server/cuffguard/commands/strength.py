"""``cuffguard strength``: a person's maximum shoulder torque (Jang 2017 Eq. 1 and T_max,D)."""

from __future__ import annotations

import argparse
import json
import sys

ORDER = 41


def add_parser(sub: argparse._SubParsersAction) -> None:
    from cuffguard.commands.analyze import add_body_arguments

    parser = sub.add_parser("strength", help="maximum shoulder torque from a hold or a dynamometer",
                            description="Maximum shoulder torque T_max (Jang et al. CHI 2017).")
    kinds = parser.add_subparsers(dest="method", metavar="METHOD", required=True)
    h = kinds.add_parser(
        "hold", help="isometric hold to failure (Eq. 1, Mathiassen's endurance curve)",
        description="T_max = −b·T_avg/ln(ET/a)·100 with a = 40.609 min, b = 0.097. T_avg comes from "
                    "--tavg-nm or from the inverse dynamics of a skeleton recording of the hold.")
    src = h.add_mutually_exclusive_group(required=True)
    src.add_argument("--tavg-nm", type=float, help="mean shoulder torque of the hold [N·m]")
    src.add_argument("--skeleton", metavar="FILE", help="skeleton recording of the hold")
    h.add_argument("--endurance-s", type=float,
                   help="endurance time [s] (default with --skeleton: the recording's duration)")
    add_body_arguments(h, held_default="Jang's 2.27 male / 1.36 female")
    h.add_argument("--json", action="store_true", help="print the result as JSON")
    h.set_defaults(func=run_hold)
    d = kinds.add_parser("dynamometer", help="direct: T_max,D from a dynamometer force",
                         description="T_max,D = (m_UA + m_LA + m_H)·G·C + F_max·(L_UA + L_LA).")
    d.add_argument("--fmax-n", type=float, required=True, help="best of three maximal pushes [N]")
    d.add_argument("--sex", choices=("male", "female"), default="male")
    d.add_argument("--mass-kg", type=float, required=True, help="body mass [kg]")
    d.add_argument("--upper-arm-m", type=float, required=True)
    d.add_argument("--forearm-m", type=float, required=True)
    d.add_argument("--hand-m", type=float, required=True)
    d.add_argument("--json", action="store_true", help="print the result as JSON")
    d.set_defaults(func=run_dynamometer)


def _emit(args: argparse.Namespace, out: dict) -> int:
    if args.json:
        print(json.dumps(out, indent=2))
    else:
        print(", ".join(f"{k} = {v:.4g}" if isinstance(v, float) else f"{k} = {v}" for k, v in out.items()))
    return 0


def run_hold(args: argparse.Namespace) -> int:
    from cuffguard.biomech.camera_pipeline import shoulder_torque_series
    from cuffguard.cli import UsageError
    from cuffguard.commands.analyze import config_from_args, load_recording
    from cuffguard.fatigue.strength import HOLD_WEIGHT_KG, hold_mean_torque, tmax_from_hold

    out: dict[str, object] = {}
    if args.skeleton:
        args.file = args.skeleton
        held = args.held_kg
        if held is None:
            held = HOLD_WEIGHT_KG[args.sex]
            print(f"note: held weight {held} kg (Jang's strength-test weight for {args.sex}s); "
                  "pass --held-kg to change it", file=sys.stderr)
        config = config_from_args(args, None, held)
        rec = load_recording(args, config)
        try:
            torque = shoulder_torque_series(rec.t, rec.joints, config)
        except ValueError as exc:
            raise UsageError(str(exc)) from None
        out["held_kg"] = held
        t_avg = hold_mean_torque(rec.t, torque.shoulder_torque_nm)
        endurance = args.endurance_s if args.endurance_s is not None else float(rec.t[-1] - rec.t[0])
        out["frames"] = rec.n_frames
    else:
        if args.endurance_s is None:
            raise UsageError("--endurance-s is required with --tavg-nm")
        t_avg, endurance = args.tavg_nm, args.endurance_s
    try:
        tmax = tmax_from_hold(t_avg, endurance)
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    out.update({"tavg_nm": t_avg, "endurance_s": endurance, "tmax_nm": tmax, "mvc_pct": 100.0 * t_avg / tmax})
    return _emit(args, out)


def run_dynamometer(args: argparse.Namespace) -> int:
    from cuffguard.biomech.segments import arm_params
    from cuffguard.cli import UsageError
    from cuffguard.fatigue.strength import tmax_direct

    try:
        arm = arm_params(args.sex, args.mass_kg, args.upper_arm_m, args.forearm_m, args.hand_m)
        tmax = tmax_direct(args.fmax_n, arm)
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    return _emit(args, {"fmax_n": args.fmax_n, "tmax_d_nm": tmax})
