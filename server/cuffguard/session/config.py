"""A session's configuration: what the clinician chose, checked once and stored as JSON with the session."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field

from cuffguard.game.pipeline import BALANCERS
from cuffguard.muscles.groups import PROTECTED_GROUPS

VERSIONS = ("controller", "baseline")
MAX_TARGET = 0.9


@dataclass(frozen=True)
class SessionConfig:
    """``targets`` per protected group in (0, 0.9]; ``margin`` past a target before a safety stop;
    ``max_duration_s`` of play; ``rating_period_s`` between exertion prompts; ``seed`` of the game;
    ``robot_setup`` overrides of the brace geometry (:func:`cuffguard.session.device_setup.robot_setup`)."""

    targets: dict[str, float]
    version: str = "controller"
    balancer: str = "predictive"
    margin: float = 0.05
    max_duration_s: float = 900.0
    rating_period_s: float = 60.0
    seed: int | None = None
    robot_setup: dict = field(default_factory=dict)
    calibration_id: int | None = None  # camera mode: the F/R fit to use (default: the patient's newest)

    def __post_init__(self) -> None:
        groups = set(PROTECTED_GROUPS)
        if set(self.targets) != groups:
            raise ValueError(f"targets must name exactly the muscle groups {sorted(groups)}, "
                             f"got {sorted(self.targets)}")
        for g, x in self.targets.items():
            if not (isinstance(x, int | float) and math.isfinite(x) and 0.0 < x <= MAX_TARGET):
                raise ValueError(f"target of {g!r} must lie in (0, {MAX_TARGET}], got {x!r}")
        if self.version not in VERSIONS:
            raise ValueError(f"version must be one of {VERSIONS}, got {self.version!r}")
        if self.balancer not in BALANCERS:
            raise ValueError(f"balancer must be one of {BALANCERS}, got {self.balancer!r}")
        if not (math.isfinite(self.margin) and 0.0 < self.margin <= 0.5):
            raise ValueError(f"margin must lie in (0, 0.5], got {self.margin!r}")
        if not (math.isfinite(self.max_duration_s) and 1.0 <= self.max_duration_s <= 4 * 3600.0):
            raise ValueError(f"max_duration_s must lie in [1, 14400] s, got {self.max_duration_s!r}")
        if not (math.isfinite(self.rating_period_s) and 1.0 <= self.rating_period_s <= 3600.0):
            raise ValueError(f"rating_period_s must lie in [1, 3600] s, got {self.rating_period_s!r}")

    @classmethod
    def from_json(cls, data: Mapping) -> SessionConfig:
        known = {"targets", "version", "balancer", "margin", "max_duration_s", "rating_period_s", "seed",
                 "robot_setup", "calibration_id"}
        values = {k: v for k, v in data.items() if k in known and v is not None}
        values["targets"] = {str(g): float(x) for g, x in dict(values.get("targets", {})).items()}
        return cls(**values)

    def to_json(self) -> dict:
        return asdict(self)
