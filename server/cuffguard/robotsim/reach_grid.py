"""Which cells of the balancer's pose grid a robot set-up can hold the arm in (pure).

A robot session's board must offer only poses the robot can take the patient's arm to: 11 % of the
thesis grid (5°) is out of the default simulated set-up's reach, 18 % of the 125 thesis test poses
(``docs/kuka-sim.md``). :func:`reach_grid` marks each grid pose with
:func:`cuffguard.robotsim.reach.reachability`'s criterion (IK over every branch and swivel, 5° joint
margin, no link through the patient, 100 N force margin). That costs ≈ 3 ms a pose, ≈ 100 s for the
35 000 poses of the 5° grid, so it evaluates a coarse lattice and refines only where it changes:
:func:`refine_mask` evaluates every ``stride``-th pose along each axis, fills each box of that lattice
whose eight corners agree, and halves the others until every pose of a disagreeing box is evaluated.
On the default set-up and 5° grid, stride 4 evaluates 8.6 % of the poses (15–17 s: the poses near the
reach's boundary cost the most) and disagrees with the exhaustive map (95 s) at 1 of 34 650 cells
(measured 2026-12-17; ``docs/kuka-sim.md``, "The board and the robot's reach"). A pocket smaller than
a lattice box whose corners agree would be missed; at that scale the reach measured here has none.
Units: rad, m.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from cuffguard.biomech.robot_angles import BraceGeometry
from cuffguard.control.fatigue_grid import GridAxes
from cuffguard.robotsim import reach
from cuffguard.robotsim.config import tool_from_geometry

#: Lattice spacing in grid steps of the first evaluated poses (20° on the 5° grid).
DEFAULT_STRIDE = 4

Box = tuple[NDArray[np.intp], NDArray[np.intp]]


@dataclass(frozen=True)
class ReachGrid:
    """``reachable[k_ar, k_se, k_pe]`` over a :class:`GridAxes` and how many poses were evaluated."""

    reachable: NDArray[np.bool_]
    evaluated: int

    @property
    def fraction(self) -> float:
        return float(self.reachable.mean())


def _corners(lo: NDArray[np.intp], hi: NDArray[np.intp]) -> NDArray[np.intp]:
    return np.array(list(itertools.product(*zip(lo, hi, strict=True))), dtype=np.intp)


def _halves(lo: NDArray[np.intp], hi: NDArray[np.intp]) -> list[Box]:
    """The boxes a box splits into when every axis longer than one step is halved."""
    cuts = [((a, (a + b) // 2), ((a + b) // 2, b)) if b - a > 1 else ((a, b),) for a, b in zip(lo, hi, strict=True)]
    return [(np.array([c[0] for c in combo]), np.array([c[1] for c in combo])) for combo in itertools.product(*cuts)]


def _lattice_boxes(shape: tuple[int, ...], stride: int) -> tuple[NDArray[np.intp], list[Box]]:
    lattice = [np.unique(np.r_[np.arange(0, n, stride), n - 1]) for n in shape]
    points = np.array(list(itertools.product(*lattice)), dtype=np.intp)
    spans = [list(itertools.pairwise(a)) or [(a[0], a[0])] for a in lattice]
    boxes = [(np.array([s[0] for s in combo]), np.array([s[1] for s in combo])) for combo in itertools.product(*spans)]
    return points, boxes


def refine_mask(shape: tuple[int, int, int], evaluate: Callable[[NDArray[np.intp]], NDArray[np.bool_]],
                stride: int = DEFAULT_STRIDE) -> tuple[NDArray[np.bool_], int]:
    """A boolean map over ``shape`` from ``evaluate(indices (N, 3)) -> (N,)``, evaluated on a lattice of
    ``stride`` and refined where a lattice box's corners disagree (module docstring); returns the map
    and the number of indices evaluated. ``stride=1`` evaluates everything."""
    if stride < 1:
        raise ValueError(f"stride must be >= 1, got {stride}")
    value, known = np.zeros(shape, dtype=bool), np.zeros(shape, dtype=bool)
    count = 0

    def run(idx: NDArray[np.intp]) -> None:
        nonlocal count
        idx = np.unique(idx, axis=0)
        idx = idx[~known[tuple(idx.T)]]
        if len(idx):
            value[tuple(idx.T)] = np.asarray(evaluate(idx), dtype=bool)
            known[tuple(idx.T)] = True
            count += len(idx)

    points, boxes = _lattice_boxes(shape, stride)
    run(points)
    while boxes:
        split: list[Box] = []
        for lo, hi in boxes:
            c = value[tuple(_corners(lo, hi).T)]
            if c.all() or not c.any():
                box = tuple(slice(a, b + 1) for a, b in zip(lo, hi, strict=True))
                value[box] = np.where(known[box], value[box], c[0])  # evaluated poses keep their value
                known[box] = True
            elif np.any(hi - lo > 1):
                split += _halves(lo, hi)
        if split:
            run(np.concatenate([_corners(lo, hi) for lo, hi in split]))
        boxes = split
    return value, count


def reach_grid(axes: GridAxes, geometry: BraceGeometry, stride: int = DEFAULT_STRIDE,
               force_margin_n: float = reach.FORCE_MARGIN_N) -> ReachGrid:
    """Reachable cells of ``axes`` for the KUKA iiwa set-up ``geometry`` (patient placement, brace on the
    flange, upper arm, gravity; as a robot device reports it). ValueError if the brace geometry is not
    one the iiwa tool model can describe."""
    tool = tool_from_geometry(geometry)
    r_bp, p_bp, _, _ = geometry.arrays()
    cols = (axes.plane_elv, axes.shoulder_elv, axes.axial_rot)

    def evaluate(idx: NDArray[np.intp]) -> NDArray[np.bool_]:
        # grid index order is (k_ar, k_se, k_pe); poses are (pe, se, ar)
        poses = np.stack([cols[0][idx[:, 2]], cols[1][idx[:, 1]], cols[2][idx[:, 0]]], axis=1)
        return reach.reachability(r_bp, p_bp, geometry.humerus_m, poses, tool=tool, force_margin_n=force_margin_n,
                                  gravity_base=geometry.gravity_base).reachable

    mask, count = refine_mask(axes.shape, evaluate, stride)
    return ReachGrid(mask, count)


__all__ = ["DEFAULT_STRIDE", "ReachGrid", "reach_grid", "refine_mask"]
