"""One simulated game, pure given a seed: player → pose → true fatigue → balancer → board → player.

The *true* fatigue comes from ``true_forces(q, qd)`` (the muscle solver along the player's actual
path, with velocities, wired at the edge) integrated with Peternel's Eq. 1 every fatigue sample time
(thesis Table II: 1/3 s; force held over the sample, as the thesis's estimator). The balancer only
knows its static grid, the measured fatigue and the pose, never the true forces. It is updated at
every fatigue sample: its inputs change only then, so this equals a 30 Hz loop at a tenth of the cost.
The player sees the board and the plot as they were ``reaction_s`` ago.

The fatigue, balancer and game stages are :class:`cuffguard.game.pipeline.Pipeline`, the same step
live sessions run (there at the device's rate); the campaign adds the simulated player and its delayed view.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from cuffguard.control.balancer import BalancerConfig, BalancerOutput
from cuffguard.control.fatigue_grid import StaticForceGrid
from cuffguard.control.predictive import PredictiveConfig
from cuffguard.fatigue.peternel import PeternelParams
from cuffguard.game.laptop import LaptopConfig, step_dot
from cuffguard.game.overshoot import group_overshoots, signed_overshoot
from cuffguard.game.pipeline import BALANCERS, Pipeline, PipelineConfig, forces_only
from cuffguard.game.players import BaselinePlayer, ControllerPlayer, PlayerConfig
from cuffguard.game.rules import GameConfig

TrueForces = Callable[[NDArray[np.float64], NDArray[np.float64]], NDArray[np.float64]]
__all__ = ["BALANCERS", "CampaignConfig", "RunResult", "run_campaign"]


@dataclass(frozen=True)
class CampaignConfig:
    version: str = "controller"
    balancer: str = "predictive"
    frame_dt_s: float = 1.0 / 30.0
    start_pose_rad: tuple[float, float, float] = (0.0, 0.35, 0.0)
    game: GameConfig = field(default_factory=GameConfig)
    player: PlayerConfig = field(default_factory=PlayerConfig)
    laptop: LaptopConfig = field(default_factory=LaptopConfig)
    thesis_config: BalancerConfig = field(default_factory=BalancerConfig)
    predictive_config: PredictiveConfig = field(default_factory=PredictiveConfig)
    record: bool = False

    def __post_init__(self) -> None:
        if self.balancer not in BALANCERS:
            raise ValueError(f"balancer must be one of {BALANCERS}, got {self.balancer!r}")
        if not 0 < self.frame_dt_s <= 0.1:
            raise ValueError(f"frame_dt_s must lie in (0, 0.1] s, got {self.frame_dt_s}")


@dataclass(frozen=True)
class RunResult:
    seed: int
    version: str
    balancer: str
    targets: dict[str, float]
    overshoot: float
    group_overshoot: dict[str, float]
    duration_s: float
    reason: str
    score: float
    hits: int
    bonuses: int
    bad_fraction: float
    trace: NDArray[np.float64] | None = None  # (k, 1 + groups) time and group fatigue per sample


def run_campaign(seed: int, targets: Mapping[str, float], grid: StaticForceGrid, params: PeternelParams,
                 true_forces: TrueForces, config: CampaignConfig = CampaignConfig(),
                 pipeline: type[Pipeline] = Pipeline) -> RunResult:
    """Play one game to its end and measure the thesis overshoot (on the live sessions' pipeline step).
    ``pipeline`` lets a benchmark time the stages (a subclass); the game does not depend on it."""
    rng = np.random.default_rng(seed)
    game_rng, player_rng = rng.spawn(2)
    game_cfg = config.game if config.game.version == config.version else GameConfig(
        version=config.version, score_rate=config.game.score_rate, enemy=config.game.enemy,
        bonus=config.game.bonus, safety_margin=config.game.safety_margin,
        max_duration_s=config.game.max_duration_s)
    pipe_cfg = PipelineConfig(balancer=config.balancer, game=game_cfg, balancer_period_s=params.sample_time_s,
                              thesis_config=config.thesis_config, predictive_config=config.predictive_config)
    pipe = pipeline(grid, params, targets, forces_only(true_forces), pipe_cfg, game_rng, config.start_pose_rad)
    board, targets = pipe.board, pipe.targets
    player = (ControllerPlayer(board, config.player, player_rng) if config.version == "controller"
              else BaselinePlayer(board, config.player, player_rng))
    q = pipe.q.copy()
    q_sample = q.copy()
    seen: deque[tuple[float, BalancerOutput, dict[str, float]]] = deque([(0.0, pipe.out, pipe.levels)])
    dt, ts = config.frame_dt_s, params.sample_time_s
    next_sample = ts
    trace = [[0.0, *pipe.levels.values()]] if config.record else None
    while not pipe.ended:
        t = pipe.t_s
        while len(seen) > 1 and seen[1][0] <= t - config.player.reaction_s:
            seen.popleft()
        _, view, view_levels = seen[0]
        state = pipe.state
        if config.version == "controller":
            intent = player.act(t, q, view, state.enemy.xy, state.bonus)  # type: ignore[call-arg]
        else:
            intent = player.act(t, q, view, state.enemy.xy, state.bonus, view_levels, targets)  # type: ignore[call-arg]
        q = step_dot(q, intent.mouse_xy, intent.layer, board, dt, config.laptop)
        if t + dt >= next_sample - 1e-9:
            # The campaign's "device" is the fatigue sampler: one muscle sample per sample time.
            pipe.observe(q, (q - q_sample) / ts, ts)
            q_sample = q.copy()
            pipe.balance(q, next_sample, force=True)
            seen.append((next_sample, pipe.out, pipe.levels))
            next_sample += ts
            if trace is not None:
                trace.append([t + dt, *pipe.levels.values()])
        pipe.tick(q, dt)
    state = pipe.state
    return RunResult(
        seed=seed, version=config.version, balancer=config.balancer if pipe.balancer is not None else "none",
        targets=targets, overshoot=signed_overshoot(state.max_levels, targets),
        group_overshoot=group_overshoots(state.max_levels, targets), duration_s=state.t_s,
        reason=str(state.reason), score=state.score, hits=state.hits, bonuses=state.bonuses,
        bad_fraction=state.bad_s / max(state.t_s, 1e-9),
        trace=None if trace is None else np.asarray(trace))
