"""``cuffguard analyze skeleton FILE``: Jang 2017 camera path on a recorded skeleton.

The defaults reproduce Jang et al.'s reference implementation (CHI 2017 code release), to which
the published F = 0.0146, R = 0.0022 belong; ``--filter``, ``--body-frame``, ``--forearm-end``,
``--hand-params`` and ``--tcm-integrator`` select the documented alternatives (docs/validation.md).
"""

from __future__ import annotations

import argparse
import sys
from typing import cast

ORDER = 40
#: Unit "up" vectors of the recording frame the user may choose (gravity is −9.80655 × up).
UP_AXES = {"x": (1, 0, 0), "y": (0, 1, 0), "z": (0, 0, 1), "-x": (-1, 0, 0), "-y": (0, -1, 0), "-z": (0, 0, -1)}
DEFAULT_F, DEFAULT_R = 0.0146, 0.0022  # Jang 2017, all subjects, reference computation
NO_TMAX = ("T_max is unknown: pass --tmax-nm (measure it with 'cuffguard strength hold' or 'strength "
           "dynamometer'). There is no population default: the published population values are measured "
           "with the arm hanging, not horizontal as Jang's T_max is, and would mis-state %MVC.")


def add_body_arguments(p: argparse.ArgumentParser, held_default: str = "0") -> None:
    """Person and model options shared by ``analyze skeleton`` and ``strength hold``."""
    p.add_argument("--side", choices=("right", "left"), default="right", help="arm to analyse (default right)")
    p.add_argument("--sex", choices=("male", "female"), default="male",
                   help="De Leva parameter set (default male)")
    p.add_argument("--mass-kg", type=float, default=75.0, help="body mass [kg] (default 75)")
    p.add_argument("--upper-arm-m", type=float, help="shoulder–elbow length [m] (default: recording mean)")
    p.add_argument("--forearm-m", type=float, help="elbow–wrist length [m] (default: recording mean)")
    p.add_argument("--hand-m", type=float, help="wrist–fingertip length [m] (default: recording mean)")
    p.add_argument("--held-kg", type=float, help=f"weight held in the hand [kg] (default {held_default})")
    p.add_argument("--filter", choices=("reference", "smoothed", "zero-phase"), default="reference",
                   help="reference (default): raw angles, causal 11-sample average on q̇ and q̈, torque "
                        "unfiltered, as Jang et al.'s reference implementation; smoothed: also a causal "
                        "average on the angles (noisy trackers); zero-phase: centred averages on angles "
                        "and torque (offline only)")
    p.add_argument("--filter-window", type=int, default=15,
                   help="angle (and zero-phase torque) window [samples] of smoothed/zero-phase (default 15)")
    p.add_argument("--derivative-window", type=int, default=11,
                   help="causal window on q̇ and q̈ [samples] (default 11, the reference's)")
    p.add_argument("--body-frame", choices=("reference", "trunk", "gravity"), default="reference",
                   help="reference (default): x0 down, z0 along SpineShoulder→Shoulder; trunk: x0 along "
                        "SpineShoulder→SpineMid; gravity: x0 down, z0 along the shoulder line")
    p.add_argument("--forearm-end", choices=("hand", "wrist"), default="hand",
                   help="joint giving the forearm direction (default hand, as the reference)")
    p.add_argument("--hand-params", choices=("fingertip", "met3"), default="fingertip",
                   help="De Leva hand parameters for a hand measured to the fingertip (default) or knuckle")
    p.add_argument("--up", choices=tuple(UP_AXES), default="y",
                   help="recording axis pointing up; gravity is 9.80655 m/s² along its opposite (default y)")


def add_parser(sub: argparse._SubParsersAction) -> None:
    parser = sub.add_parser("analyze", help="offline analysis of recordings",
                            description="Analyse a recording offline.")
    kinds = parser.add_subparsers(dest="kind", metavar="KIND", required=True)
    p = kinds.add_parser(
        "skeleton", help="skeleton recording → shoulder torque, %%MVC, TCM states, Borg, CE",
        description="Jang et al. CHI 2017: shoulder torque by inverse dynamics, three-compartment "
                    "fatigue, estimated Borg CR10 and Consumed Endurance for one arm. Defaults reproduce "
                    "Jang et al.'s reference implementation. Format of FILE: docs/recordings.md.")
    p.add_argument("file", metavar="FILE", help="skeleton recording (.csv or .jsonl)")
    add_body_arguments(p)
    p.add_argument("--tmax-nm", type=float, help="maximum shoulder torque [N·m] (required)")
    p.add_argument("--F", dest="F", type=float, default=DEFAULT_F,
                   help=f"TCM fatigue rate [1/s] (default {DEFAULT_F})")
    p.add_argument("--R", dest="R", type=float, default=DEFAULT_R,
                   help=f"TCM recovery rate [1/s] (default {DEFAULT_R})")
    p.add_argument("--tcm-integrator", choices=("per-frame", "substeps"), default="per-frame",
                   help="one Euler step per frame from the 3rd (default, reference) or ≤ 10 ms sub-steps")
    p.add_argument("--ce-mode", choices=("instantaneous", "running_mean"), default="instantaneous",
                   help="%%MVC used by Consumed Endurance: per frame (default) or mean since the start")
    p.add_argument("--ratings", metavar="RATINGS.csv",
                   help="Borg ratings (t_s,borg): report CE per rating period (Jang's comparison)")
    p.add_argument("--periods-out", metavar="FILE.csv",
                   help="write the per-rating-period table there (default: standard error)")
    p.add_argument("--out", metavar="FILE.csv", help="output CSV (default: standard output)")
    p.add_argument("--no-progress", action="store_true", help="never show a progress bar")
    p.set_defaults(func=run)


#: Frames above which the progress bar shows even when stderr is not a terminal.
LONG_FILE_FRAMES = 200_000


def config_from_args(args: argparse.Namespace, tmax_nm: float | None, held_kg: float = 0.0):
    from cuffguard.biomech.arm4 import G_REFERENCE
    from cuffguard.biomech.camera_pipeline import CameraConfig, TCMIntegrator
    from cuffguard.biomech.filters import FilterConfig
    from cuffguard.cli import UsageError
    from cuffguard.fatigue.tcm import TCMParams

    try:
        tcm = TCMParams(F=getattr(args, "F", DEFAULT_F), R=getattr(args, "R", DEFAULT_R))
        filters = FilterConfig(mode=args.filter.replace("-", "_"), angle_window=args.filter_window,
                               torque_window=args.filter_window, derivative_window=args.derivative_window)
        up_x, up_y, up_z = UP_AXES[args.up]
        # An argparse choice; CameraConfig.__post_init__ rejects anything else.
        integrator = cast(TCMIntegrator, getattr(args, "tcm_integrator", "per-frame").replace("-", "_"))
        return CameraConfig(
            side=args.side, sex=args.sex, mass_kg=args.mass_kg, tmax_nm=tmax_nm,
            upper_arm_m=args.upper_arm_m, forearm_m=args.forearm_m, hand_m=args.hand_m,
            held_kg=held_kg, tcm=tcm, filters=filters, frame_mode=args.body_frame,
            forearm_end=args.forearm_end, hand_to=args.hand_params,
            ce_mode=getattr(args, "ce_mode", "instantaneous"),
            tcm_integrator=integrator,
            gravity=(-G_REFERENCE * up_x, -G_REFERENCE * up_y, -G_REFERENCE * up_z),
        )
    except ValueError as exc:
        raise UsageError(str(exc)) from None


def load_recording(args: argparse.Namespace, config):
    """Read the joints ``config`` needs (Hand and Wrist stand in for each other); the hand joints
    are optional extras that serve to measure the segments. UsageError on bad files."""
    from cuffguard.biomech.camera_pipeline import usable_frames
    from cuffguard.cli import UsageError
    from cuffguard.recordings.skeleton_io import RecordingError, SkeletonRecording, available_joints, read_skeleton

    s = args.side.capitalize()
    try:
        present = dict.fromkeys(available_joints(args.file))
        required = config.joint_names(present)
        rec = read_skeleton(args.file, required, optional=[f"Wrist{s}", f"Hand{s}", f"HandTip{s}"])
    except (RecordingError, OSError) as exc:
        raise UsageError(str(exc)) from None
    try:
        good = usable_frames(config, rec.joints)
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    if not good.all():  # degenerate geometry (untracked joints collapsed onto each other)
        rec = SkeletonRecording(t=rec.t[good], joints={k: v[good] for k, v in rec.joints.items()},
                                skipped_frames=rec.skipped_frames + int((~good).sum()))
    if rec.n_frames < 3:
        raise UsageError(f"{args.file}: only {rec.n_frames} usable frames")
    return rec


def _periods(args: argparse.Namespace, t, result) -> None:
    import numpy as np

    from cuffguard.cli import UsageError
    from cuffguard.fatigue.borg import borg_from_ce
    from cuffguard.fatigue.consumed_endurance import ce_per_period
    from cuffguard.recordings.ratings import read_ratings
    from cuffguard.recordings.skeleton_io import RecordingError

    try:
        rt, rb = read_ratings(args.ratings)
        ce = ce_per_period(t, result.ce_pct, rt)
    except (RecordingError, OSError, ValueError) as exc:
        raise UsageError(str(exc)) from None
    mf = np.interp(rt, t, result.mf_pct)
    starts = np.concatenate([[t[0]], rt[:-1]])
    table = np.column_stack([starts, rt, rb, ce, borg_from_ce(ce), mf, 0.0875 * mf])
    header = "period_start_s,rating_t_s,borg,ce_mean_pct,borg_from_ce,mf_pct,borg_from_mf"
    np.savetxt(args.periods_out if args.periods_out else sys.stderr, table, delimiter=",", header=header,
               comments="", fmt="%.6f")


def run(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from cuffguard.biomech.camera_pipeline import fatigue_from_torque, shoulder_torque_series
    from cuffguard.cli import UsageError
    from cuffguard.recordings.analysis_io import write_analysis_csv

    if args.tmax_nm is None:
        raise UsageError(NO_TMAX)
    config = config_from_args(args, args.tmax_nm, 0.0 if args.held_kg is None else args.held_kg)
    rec = load_recording(args, config)
    show = not args.no_progress and (sys.stderr.isatty() or rec.n_frames > LONG_FILE_FRAMES)
    with tqdm(total=2 * rec.n_frames, unit="frame", file=sys.stderr, disable=not show,
              desc="analyze") as bar:
        try:
            torque = shoulder_torque_series(rec.t, rec.joints, config)
            bar.update(rec.n_frames)
            result = fatigue_from_torque(rec.t, torque, config)
            bar.update(rec.n_frames)
        except ValueError as exc:
            raise UsageError(str(exc)) from None
    arm = torque.arm
    print(f"frames: {rec.n_frames} processed, {rec.skipped_frames} skipped (NaN or untracked); "
          f"lengths upper arm {arm.upper_arm_m:.3f} m, forearm {arm.forearm_m:.3f} m, "
          f"hand {arm.hand.length_m:.3f} m; T_max {result.tmax_nm:.1f} N·m; filter {config.filters.mode}",
          file=sys.stderr)
    columns = {
        "t_s": rec.t, "shoulder_torque_nm": torque.shoulder_torque_nm, "mvc_pct": result.mvc_pct,
        "ma_pct": result.ma_pct, "mr_pct": result.mr_pct, "mf_pct": result.mf_pct,
        "borg": result.borg, "ce_pct": result.ce_pct,
    }
    write_analysis_csv(args.out if args.out else sys.stdout, columns)
    if args.ratings:
        _periods(args, rec.t, result)
    return 0
