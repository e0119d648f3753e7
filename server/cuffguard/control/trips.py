"""What a trip to an offered pose costs: the fatigue a group gains on the way there (pure).

No source equation: this models the player, not the muscles. Traced simulated games (issue 12) showed
that the end game's overshoot is picked up *between* regions: when the board moves, the player crosses
unchecked poses, and a region that is near in the board's plane can lie behind poses that load the
group that should rest at 0.02–0.03/s. The predictive balancer therefore prices every candidate pose
by the fatigue each group would gain on the trip to it, and offers the affordable ones.

Trip model: the player moves in a straight line in (pe, se, ar) from the grid pose they stand on, at
most ``speed_rad_s`` in the board plane and ``rotation_rad_s`` in axial rotation (the laptop dot's
limits, :class:`cuffguard.game.laptop.LaptopConfig`), so the trip lasts
T = max(‖Δ(pe, se)‖ / speed, |Δar| / rotation) [s]. The gain of a group is the midpoint sum of its
rate [1/s] at S evenly spaced nearest grid poses along the line, times T / S, with S at least
``samples`` and at least the trip's length in grid steps (no cell on the way is skipped).

``path="worst"`` (the balancer's default since 2026-12-18; docs/validation.md "Trips priced on the worse
of two paths") prices each trip by the larger of two paths of the same duration T for each group:
the straight line, and the plane move and the layer change starting together and each ending at its
own pace (the laptop dot's own motion: :func:`cuffguard.game.laptop.step_dot` limits each axis
separately), so a trip that is cheap on one path and dear on the other counts as dear.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from cuffguard.control.fatigue_grid import GridAxes
from cuffguard.control.regions import Labelling, connected_to, label_layers

#: Cells priced per region: its nearest ones (the player heads for the nearest cell of a region).
NEAREST_PER_REGION = 16


@dataclass(frozen=True)
class TripModel:
    """``steps_rad`` grid step per index axis (ar, se, pe) [rad]; speeds [rad/s]; ``samples`` the fewest
    samples per trip."""

    steps_rad: tuple[float, float, float]
    speed_rad_s: float = 0.6
    rotation_rad_s: float = 0.8
    samples: int = 12
    path: str = "line"

    def __post_init__(self) -> None:
        if not (min(self.steps_rad) > 0 and self.speed_rad_s > 0 and self.rotation_rad_s > 0 and self.samples >= 1
                and self.path in ("line", "worst")):
            raise ValueError(f"invalid TripModel {self}")

    @classmethod
    def for_axes(cls, axes: GridAxes, speed_rad_s: float, rotation_rad_s: float, path: str = "line") -> TripModel:
        """The model on a grid's (evenly spaced) axes, at the given speeds [rad/s]
        (:class:`~cuffguard.control.predictive_config.PredictiveConfig`'s)."""
        steps = tuple(float(np.mean(np.diff(a))) for a in (axes.axial_rot, axes.shoulder_elv, axes.plane_elv))
        return cls(steps, speed_rad_s, rotation_rad_s, path=path)  # type: ignore[arg-type]

    def longest_s(self, shape: tuple[int, int, int]) -> float:
        """Duration [s] of the longest trip on a grid of ``shape`` (corner to corner)."""
        span = [(n - 1) * s for n, s in zip(shape, self.steps_rad, strict=True)]
        return max(float(np.hypot(span[1], span[2])) / self.speed_rad_s, span[0] / self.rotation_rad_s)

    def axis_times_s(self, start: ArrayLike,
                     cells: NDArray[np.intp]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """How long [s] the plane move and the layer change from grid index ``start`` to each of ``cells``
        (N, 3) grid indices take, each at its own speed."""
        d = (cells - np.asarray(start)) * np.asarray(self.steps_rad)
        return np.hypot(d[:, 1], d[:, 2]) / self.speed_rad_s, np.abs(d[:, 0]) / self.rotation_rad_s

    def durations_s(self, start: ArrayLike, cells: NDArray[np.intp]) -> NDArray[np.float64]:
        """Trip durations [s] from grid index ``start`` to each of ``cells`` (N, 3) grid indices."""
        return np.maximum(*self.axis_times_s(start, cells))


def trip_gains(rates: list[NDArray[np.float64]], start: tuple[int, int, int], cells: NDArray[np.intp],
               model: TripModel) -> NDArray[np.float64]:
    """(len(rates), N) fatigue [-] each rate grid [1/s] (shape of the grid) accrues on the trip from
    ``start`` to each of ``cells`` (N, 3) (module docstring); 0 for the start cell itself."""
    cells = np.asarray(cells, dtype=np.intp).reshape(-1, 3)
    s = np.asarray(start, dtype=float)
    # At least one sample per grid step of the longest trip, so a one-cell hot wall is never skipped.
    samples = max(model.samples, int(np.abs(cells - s).max(initial=0)))
    fractions = (np.arange(samples) + 0.5)[None, :] / samples
    d = cells - s
    t_plane, t_ar = model.axis_times_s(s, cells)
    dt = np.maximum(t_plane, t_ar) / samples
    # Flat indices into the raveled grids: one take per grid instead of a three-array fancy index
    # (≈ 3× faster on the slowest updates, same values in the same order).
    flat = [r.reshape(-1) for r in rates]
    strides = _strides(rates[0].shape)
    line = _flat_points(s, d, (fractions, fractions, fractions), strides)
    out = np.empty((len(rates), len(cells)))
    for i, r in enumerate(flat):
        out[i] = r.take(line).sum(axis=1) * dt
    if model.path == "worst":
        apart = _flat_points(s, d, _per_axis_fractions(fractions, t_plane, t_ar), strides)
        for i, r in enumerate(flat):
            out[i] = np.maximum(out[i], r.take(apart).sum(axis=1) * dt)
    return out


def _strides(shape: tuple[int, ...]) -> tuple[int, int, int]:
    """Element strides of a C-ordered (layers, rows, cols) grid (``np.ravel_multi_index`` does the same
    with bounds checks, ≈ 10 % slower on the slowest calls; the points are in the grid by construction)."""
    return shape[1] * shape[2], shape[2], 1


def _flat_points(s: NDArray[np.float64], d: NDArray[np.float64],
                 fractions: tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]],
                 strides: tuple[int, int, int]) -> NDArray[np.intp]:
    """(N, S) flat grid indices of the nearest poses at ``s + d·f`` per index axis (ar, se, pe), with
    ``fractions`` f per axis, each (N, S) or (1, S)."""
    out = np.zeros(np.broadcast_shapes(d[:, :1].shape, *(f.shape for f in fractions)), dtype=np.intp)
    for axis, (f, stride) in enumerate(zip(fractions, strides, strict=True)):
        out += np.rint(s[axis] + d[:, axis : axis + 1] * f).astype(np.intp) * stride
    return out


def _per_axis_fractions(fractions: NDArray[np.float64], t_plane: NDArray[np.float64],
                        t_ar: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64],
                                                            NDArray[np.float64]]:
    """Per index axis (ar, se, pe), the (N, S) fractions of the way done at the straight line's S times
    when the plane move (``t_plane`` [s]) and the layer change (``t_ar``) start together and each ends
    at its own pace (module docstring)."""
    tau = fractions * np.maximum(t_plane, t_ar)[:, None]  # (N, S) [s]
    with np.errstate(divide="ignore", invalid="ignore"):
        f_plane = np.where(t_plane[:, None] > 0, np.clip(tau / t_plane[:, None], 0.0, 1.0), 1.0)
        f_ar = np.where(t_ar[:, None] > 0, np.clip(tau / t_ar[:, None], 0.0, 1.0), 1.0)
    return f_ar, f_plane, f_plane


def affordable(mask: NDArray[np.bool_], rates: list[NDArray[np.float64]], allowances: list[float],
               start: tuple[int, int, int], model: TripModel, slack: float,
               min_cells: int = 1, labelled: Labelling | None = None, previous: NDArray[np.bool_] | None = None,
               switch_cost_s: float = 0.0) -> tuple[NDArray[np.bool_], float]:
    """The regions of ``mask`` (per layer, in-plane connected, ≥ ``min_cells`` cells) that the player can
    reach cheaply, and their price. A region's price is its cheapest cell's excess: the most any
    group's trip gain exceeds its allowance [-]; each region is priced by its :data:`NEAREST_PER_REGION`
    nearest cells. Kept are the regions priced within ``slack`` [-] of the cheapest (leaving the
    current pose costs the same whichever way the player goes, so the cheapest trip may still exceed
    an allowance). ``mask`` itself is returned, unpriced, when the player already stands in it
    (price 0), when no trip on this grid could exceed an allowance (early in a game; price 0) and
    when no region is big enough (price inf). ``labelled``: :func:`label_layers` of ``mask``, if the
    caller has it. With ``previous`` (the board the player was last shown) and ``switch_cost_s`` [s] > 0, a
    region that does not overlap ``previous`` also costs each group its rate at ``start`` over
    ``switch_cost_s`` (rule 14 of :mod:`cuffguard.control.predictive`: the player goes on towards the old
    board for a reaction time)."""
    if mask[start]:
        return mask, 0.0  # the player stands on an offered pose: no trip to price
    longest = model.longest_s(mask.shape)
    if all(float(np.max(r)) * longest <= a for r, a in zip(rates, allowances, strict=True)):
        return mask, 0.0
    labels, n = label_layers(mask) if labelled is None else labelled
    sizes = np.bincount(labels.ravel(), minlength=n + 1)
    if int(sizes[1:].max(initial=0)) < min_cells:
        return mask, float("inf")  # no region big enough (most failed widening steps end here)
    big = labels > 0
    big[big] = sizes[labels[big]] >= min_cells
    cells = np.argwhere(big)
    ids = labels[tuple(cells.T)]
    cells, ids = _nearest_per_region(cells, ids, model.durations_s(start, cells), NEAREST_PER_REGION)
    gains = trip_gains(rates, start, cells, model)
    if previous is not None and switch_cost_s > 0:
        kept = np.zeros(n + 1, dtype=bool)  # the regions the previous board overlaps
        kept[labels[previous & big]] = True
        switch = np.array([max(float(r[start]), 0.0) * switch_cost_s for r in rates])
        gains[:, ~kept[ids]] += switch[:, None]
    excess = np.max(gains - np.asarray(allowances, dtype=float)[:, None], axis=0).clip(min=0.0)
    price = np.full(n + 1, np.inf)
    np.minimum.at(price, ids, excess)
    best = float(price.min())
    keep = price <= best + slack
    keep[0] = False
    return keep[labels], best


def _nearest_per_region(cells: NDArray[np.intp], ids: NDArray[np.int32], durations: NDArray[np.float64],
                        k: int) -> tuple[NDArray[np.intp], NDArray[np.int32]]:
    """The ``k`` cells of each region with the shortest trips (the player heads for the nearest cell,
    and pricing every cell of a large region costs milliseconds per update for nothing)."""
    order = np.lexsort((durations, ids))
    sorted_ids = ids[order]
    first = np.searchsorted(sorted_ids, sorted_ids, side="left")
    keep = order[np.arange(order.size) - first < k]
    return cells[keep], ids[keep]


def waypoints(mask: NDArray[np.bool_], safe: NDArray[np.bool_]) -> NDArray[np.bool_]:
    """Safe cells from which ``mask`` can be reached through safe cells (the player's trips change layer
    and plane at once): where to send a player whose every direct trip is dear."""
    return connected_to(mask, safe)


__all__ = ["TripModel", "affordable", "trip_gains", "waypoints"]
