"""``cuffguard bench balancer``: one balancer update on the default grid (target ≤ 5 ms, ≥ 30 Hz loop).

An update = rescale the static grid by the current fatigue (rates of every pose), Eq. 2–3 mask (or the
predictive criteria), largest region per layer, intensity map. Fatigue levels are drawn mid-game.
With ``--games K`` the predictive balancer is also timed in K whole simulated games (the five default
cases in turn, the simulated player, the static grid's forces as truth): the end game — rest boards,
safe and priced trips, hand-overs — costs more than the mid-game trajectory ever reaches. Those games'
boards are also hashed (``predictive_game_boards_sha256``): the games depend on their seeds only, so a
change meant to be exact (a speed-up, a refactor) must leave the hash as it was.
"""

from __future__ import annotations

import argparse
import hashlib
import time

NAME = "balancer"
HELP = "time one fatigue-balancer update on the default 5° grid"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--updates", type=int, default=300, help="updates to time per balancer")
    parser.add_argument("--resolution-deg", type=float, default=5.0)
    parser.add_argument("--balancer", choices=("thesis", "predictive"), default="predictive",
                        help="which one the headline keys report (both are always measured)")
    parser.add_argument("--games", type=int, default=5,
                        help="whole simulated games to time the predictive balancer in (0: skip)")


def _time(balancer, grid, updates: int, rng) -> list[float]:
    """Milliseconds per update along a mid-game trajectory: fatigue creeping up, pose drifting."""
    import numpy as np

    out = []
    poses = grid.axes.poses()
    v = np.full(len(grid.names), 0.05)
    k_pose = int(rng.integers(len(poses)))
    for k in range(updates):
        v = np.minimum(v + rng.uniform(0.0, 0.002, v.size), 0.4)
        k_pose = int(np.clip(k_pose + rng.integers(-40, 41), 0, len(poses) - 1))
        t0 = time.perf_counter()
        balancer.update(v, poses[k_pose], k / 30.0)
        out.append((time.perf_counter() - t0) * 1e3)
    return out


def _time_games(grid, params, games: int) -> tuple[list[float], int, str]:
    """Milliseconds per predictive-balancer update over ``games`` whole games (seeded, one process),
    the number of games that ended with the targets reached, and a SHA-256 of every board (mask and mode)."""
    import numpy as np

    from cuffguard.commands.simulate import DEFAULT_CASES, parse_cases
    from cuffguard.control.fatigue_grid import forces_at
    from cuffguard.game.campaign import CampaignConfig, run_campaign
    from cuffguard.game.pipeline import Pipeline
    from cuffguard.game.rules import GameConfig

    times: list[float] = []
    boards = hashlib.sha256()

    class TimedPipeline(Pipeline):
        def balance(self, q, t_s: float, force: bool = False) -> bool:
            t0 = time.perf_counter()
            updated = super().balance(q, t_s, force)
            if updated:
                times.append((time.perf_counter() - t0) * 1e3)
                boards.update(np.packbits(self.out.allowed).tobytes())
                boards.update(self.out.mode.encode())
            return updated

    cases = parse_cases(DEFAULT_CASES)
    config = CampaignConfig(game=GameConfig(max_duration_s=900.0))
    completed = 0
    for k in range(games):
        infra, supra = cases[k % len(cases)]
        r = run_campaign(k, {"infraspinatus": infra, "supraspinatus": supra}, grid, params,
                         lambda q, qd: forces_at(grid, q), config, pipeline=TimedPipeline)
        completed += r.reason == "completed"
    return times, completed, boards.hexdigest()


def run(args: argparse.Namespace) -> dict:
    import numpy as np

    from cuffguard.control.balancer import ThesisBalancer
    from cuffguard.control.fatigue_grid import GridAxes
    from cuffguard.control.predictive_balancer import PredictiveBalancer
    from cuffguard.fatigue.muscle_groups import thesis_params
    from cuffguard.session.grid_cache import load_or_build_grid

    grid, key = load_or_build_grid(GridAxes.thesis(np.deg2rad(args.resolution_deg)), progress=True)
    params = thesis_params(names=grid.names)
    targets = {"infraspinatus": 0.45, "supraspinatus": 0.45}
    result: dict = {"grid_points": grid.axes.size, "grid_shape": list(grid.axes.shape), "grid_key": key[:16]}
    for kind, cls in (("thesis", ThesisBalancer), ("predictive", PredictiveBalancer)):
        ms = np.array(_time(cls(grid, params, targets), grid, max(10, args.updates), np.random.default_rng(0)))
        result[f"{kind}_update_ms_median"] = float(np.median(ms))
        result[f"{kind}_update_ms_p99"] = float(np.percentile(ms, 99))
    if args.games > 0:
        times, completed, boards = _time_games(grid, params, args.games)
        game_ms = np.array(times)
        result.update(predictive_game_update_ms_median=float(np.median(game_ms)),
                      predictive_game_update_ms_p99=float(np.percentile(game_ms, 99)),
                      predictive_game_updates=len(times), games=args.games, games_completed=completed,
                      predictive_game_boards_sha256=boards)
    result["balancer"] = args.balancer
    result["update_ms_median"] = result[f"{args.balancer}_update_ms_median"]
    result["update_ms_p99"] = result[f"{args.balancer}_update_ms_p99"]
    return result
