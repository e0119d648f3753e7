"""The thesis fatigue balancer (Engbers 2025, §II-B3, Eq. 2–3, Fig. 4).

Eq. 2: needed fatigue ``z = x − y`` per group (x target, y current fatigue, both in [0, 1]).
Eq. 3: ``n`` is the group that needs more (``z_n ≥ z_m``), ``r = z_n / z_m``; the allowed poses are
``r·G_m − thr ≤ G_n ≤ r·G_m + thr`` on the grid G rescaled by the current fatigue (here: fatigue
rates [1/s], :func:`cuffguard.control.fatigue_grid.rate_grids`); ``diff = G_n − G_m`` on the mask is
the background ("lighter areas fatigue the muscle that needs to fatigue the most"); the grid is sliced
into axial-rotation layers and only the largest region of each layer is kept.

Units: the thesis gives ``thr`` in grid units without a value. Rates shrink as fatigue grows (the
``1 − V`` of Eq. 1), so we state ``thr`` as a fraction of a rate scale: the median positive rate of
group n over the valid poses at this update. Edges the thesis leaves open:

* one group at target (``z ≤ 0``): allow the poses where it rests or barely moves
  (rate ≤ ``rest_tolerance``·scale) while the other still fatigues (mode ``"rest_other"``);
* no pose within ``thr``: multiply ``thr`` by ``widen_factor`` up to ``max_widen`` times and report
  the count; if still empty, allow the best 2 % of poses by ratio error (mode ``"ratio_fallback"``);
* both at target: ``game_over`` with an empty board (mode ``"over"``).

``BalancerConfig(grid="scaled_forces")`` is the thesis's grid literally (§II-A, Fig. 3–4: "a fatigue
grid unscaled by the current fatigue and independent of time … the exerted force … only scaled by
the capacity"): G_g = max over the group's bundles of k·F_i/C_i [1/s] (k the slowdown), fixed for
the whole game; Eq. 3 and the rest unchanged. (The thesis also refreshed the grid from the live
solver during play; here the static grid stands for it.) The default ``"rates"`` uses the grid
rescaled by the current fatigue instead.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from cuffguard.control.fatigue_grid import RateModel, StaticForceGrid, group_levels
from cuffguard.control.regions import Labelling, largest_region_per_layer
from cuffguard.fatigue.peternel import PeternelParams


@dataclass(frozen=True)
class BalancerConfig:
    """``threshold`` and ``rest_tolerance`` are fractions of the rate scale (see module docstring)."""

    threshold: float = 0.15
    rest_tolerance: float = 0.02
    widen_factor: float = 1.5
    max_widen: int = 8
    largest_region: bool = True
    #: "rates": fatigue rates at the current fatigue; "scaled_forces": the thesis's literal grid.
    grid: str = "rates"

    def __post_init__(self) -> None:
        if self.grid not in ("rates", "scaled_forces"):
            raise ValueError(f"BalancerConfig.grid must be 'rates' or 'scaled_forces', got {self.grid!r}")
        if not self.threshold > 0 or self.rest_tolerance < 0 or not self.widen_factor > 1 or self.max_widen < 0:
            raise ValueError(f"invalid BalancerConfig {self}")


@dataclass(frozen=True)
class BalancerOutput:
    """One balancer update: per layer an allowed map and an intensity map in [0, 1] (0 where not allowed).

    ``mode`` is ``"ratio"``, ``"ratio_fallback"``, ``"rest_other"``, ``"catch_up"`` or ``"over"``;
    ``needs`` is the group that needs more fatigue (n), ``ratio`` r = z_n/z_m (inf if m is at target),
    ``threshold`` the absolute band used [1/s], ``widened`` how often it was widened.
    """

    allowed: NDArray[np.bool_]
    intensity: NDArray[np.float64]
    mode: str
    needs: str | None
    ratio: float
    threshold: float
    widened: int
    levels: dict[str, float]
    game_over: bool


def needed_fatigue(levels: Mapping[str, float], targets: Mapping[str, float]) -> dict[str, float]:
    """Thesis Eq. 2: z = x − y per group."""
    if set(levels) != set(targets):
        raise ValueError(f"targets {sorted(targets)} must name the groups {sorted(levels)}")
    return {g: float(targets[g]) - float(levels[g]) for g in levels}


def check_targets(targets: Mapping[str, float], groups: tuple[str, ...]) -> dict[str, float]:
    if set(targets) != set(groups):
        raise ValueError(f"targets must name exactly the groups {list(groups)}, got {list(targets)}")
    for g, x in targets.items():
        if not 0.0 < float(x) < 1.0:
            raise ValueError(f"target fatigue of {g!r} must lie in (0, 1), got {x}")
    return {g: float(targets[g]) for g in groups}


def rate_scale(rates: NDArray[np.float64], valid: NDArray[np.bool_]) -> float:
    """Median positive rate [1/s] over valid poses (a floor keeps it positive on all-rest grids)."""
    pos = rates[valid & (rates > 0)]
    return float(np.median(pos)) if pos.size else 1e-9


def normalise(values: NDArray[np.float64], allowed: NDArray[np.bool_]) -> NDArray[np.float64]:
    """Map ``values`` on ``allowed`` linearly onto [0, 1] (1 = lightest); 0 elsewhere. Allowed cells whose
    value is not finite (a waypoint board offers safe cells outside the ratio band, where the predicted
    overshoot is infinite) get 0, or 1 for +inf; the finite ones span [0, 1] alone."""
    out = np.zeros(values.shape)
    if not allowed.any():
        return out
    sel = values[allowed]
    scaled = np.where(sel == np.inf, 1.0, 0.0)
    finite = np.isfinite(sel)
    if finite.any():
        lo, hi = float(sel[finite].min()), float(sel[finite].max())
        scaled[finite] = (sel[finite] - lo) / (hi - lo) if hi > lo else 1.0
    out[allowed] = scaled
    return out


def finish(allowed: NDArray[np.bool_], values: NDArray[np.float64], config: BalancerConfig,
           anchor: tuple[int, int, int] | None = None, anchor_min_cells: int = 1,
           nearest_everywhere: bool = False, labels: Labelling | None = None,
           **fields: object) -> BalancerOutput:
    """Largest region per layer (or the player's own, see :func:`largest_region_per_layer`; regions
    under ``anchor_min_cells`` dropped; ``labels`` the mask's labelling if the caller has it), then the
    intensity map over what is left."""
    if config.largest_region:
        allowed = largest_region_per_layer(allowed, anchor, anchor_min_cells, drop_smaller_than=anchor_min_cells,
                                           nearest_everywhere=nearest_everywhere, labelled=labels)
    return BalancerOutput(allowed=allowed, intensity=normalise(values, allowed), **fields)  # type: ignore[arg-type]


def thesis_balance(
    rates: Mapping[str, NDArray[np.float64]],
    levels: Mapping[str, float],
    targets: Mapping[str, float],
    valid: NDArray[np.bool_],
    config: BalancerConfig = BalancerConfig(),
) -> BalancerOutput:
    """Thesis Eq. 2–3 on rate grids ``rates[group]`` (shape (n_ar, n_se, n_pe), 1/s)."""
    z = needed_fatigue(levels, targets)
    a, b = tuple(rates)
    if z[a] <= 0 and z[b] <= 0:
        empty = np.zeros(valid.shape, dtype=bool)
        return BalancerOutput(empty, np.zeros(valid.shape), "over", None, float("nan"), 0.0, 0, dict(levels), True)
    n, m = (a, b) if z[a] >= z[b] else (b, a)
    g_n, g_m = rates[n], rates[m]
    scale = rate_scale(g_n, valid)
    if z[m] <= 0:
        # m is at target: it should rest (or barely move) while n keeps fatiguing.
        allowed = valid & (g_m <= config.rest_tolerance * scale) & (g_n > 0)
        return finish(allowed, g_n - g_m, config, mode="rest_other", needs=n, ratio=float("inf"),
                      threshold=config.rest_tolerance * scale, widened=0, game_over=False, levels=dict(levels))
    r = z[n] / z[m]
    residual = np.abs(g_n - r * g_m)
    thr = config.threshold * scale
    for widened in range(config.max_widen + 1):
        allowed = valid & (residual <= thr)
        if allowed.any():
            return finish(allowed, g_n - g_m, config, mode="ratio", needs=n, ratio=r, threshold=thr,
                          widened=widened, game_over=False, levels=dict(levels))
        if widened < config.max_widen:
            thr *= config.widen_factor
    cut = np.quantile(residual[valid], 0.02) if valid.any() else 0.0
    allowed = valid & (residual <= cut)
    return finish(allowed, g_n - g_m, config, mode="ratio_fallback", needs=n, ratio=r, threshold=float(cut),
                  widened=config.max_widen, game_over=False, levels=dict(levels))


def scaled_force_grids(grid: StaticForceGrid, params: PeternelParams) -> dict[str, NDArray[np.float64]]:
    """The thesis's "scaled forces" per group: max over its bundles of k·F/C [1/s] (module docstring)."""
    n = len(grid.names)
    cap = np.broadcast_to(np.asarray(params.capacity_ns, dtype=float), (n,)).reshape(n, 1, 1, 1)
    scaled = params.slowdown * np.maximum(grid.bundle_major, 0.0) / cap
    return {g: scaled[idx].max(axis=0) for g, idx in grid.members.items()}


class ThesisBalancer:
    """The plain thesis balancer over a static force grid (holds only its configuration)."""

    kind = "thesis"

    def __init__(self, grid: StaticForceGrid, params: PeternelParams, targets: Mapping[str, float],
                 config: BalancerConfig = BalancerConfig()) -> None:
        self.grid, self.params, self.config = grid, params, config
        self.targets = check_targets(targets, grid.group_names)
        self.model = RateModel(grid, params)
        self._scaled = scaled_force_grids(grid, params) if config.grid == "scaled_forces" else None

    def update(self, v_bundles: ArrayLike, pose: ArrayLike | None = None, t_s: float | None = None) -> BalancerOutput:
        """One update from the current per-bundle fatigue (``pose``/``t_s`` unused: no feedback state)."""
        rates = self._scaled if self._scaled is not None else self.model.rates(v_bundles)
        return thesis_balance(rates, group_levels(self.grid, v_bundles), self.targets, self.grid.valid, self.config)
