"""Per-person fit of the TCM rates F and R to Borg CR10 ratings (Jang et al. CHI 2017, "Model
Fitting" and the leave-one-out cross-validation of "Model Performance").

    minimise_{F,R}  sqrt( (1/n) Σ_i [φ(M_F(t_i)) − B_i]² ),   φ(x) = 0.0875·x
    subject to      F ∈ [0.001, 0.0182·100],  R ∈ [0.001, 0.00168·100]

M_F comes from :func:`tcm.simulate_batch` driven by TL = %MVC, and is read at each rating time by
linear interpolation. Jang used MATLAB's pattern search (Audet & Dennis 2002); so do we, in
log(F), log(R): a coarse log-spaced grid over the whole box picks the start, then a compass-plus-
diagonal poll moves to the best better neighbour and doubles the step, or else halves it,
clipped to the bounds, until the step is below ``tol_log`` (0.1 %). All points of a poll are
simulated in one vectorised pass. The TL series is first averaged over ``resample_s`` blocks:
M_F evolves over minutes, so 0.5 s blocks, integrated by the piecewise-exponential scheme of
:func:`tcm.simulate_batch`, change M_F by < 0.01 % against the 0.01 s Euler analysis — far
below rating noise — and make a fit ~25× cheaper.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TypedDict, Unpack

import numpy as np
from numpy.typing import ArrayLike, NDArray

from cuffguard.fatigue.borg import PHI_SLOPE
from cuffguard.fatigue.tcm import FREY_LAW_SHOULDER_F, FREY_LAW_SHOULDER_R, simulate_batch

F_BOUNDS = (0.001, FREY_LAW_SHOULDER_F * 100.0)
R_BOUNDS = (0.001, FREY_LAW_SHOULDER_R * 100.0)


@dataclass(frozen=True)
class Session:
    """One recording for fitting: target load series [%MVC] at ``t`` [s] and ratings (0–10) at ``rating_t``."""

    t: NDArray[np.float64]
    mvc_pct: NDArray[np.float64]
    rating_t: NDArray[np.float64]
    rating: NDArray[np.float64]

    @staticmethod
    def of(t: ArrayLike, mvc_pct: ArrayLike, rating_t: ArrayLike, rating: ArrayLike) -> Session:
        t, tl = np.asarray(t, float), np.asarray(mvc_pct, float)
        rt, rb = np.asarray(rating_t, float), np.asarray(rating, float)
        if t.ndim != 1 or tl.shape != t.shape or t.size < 2:
            raise ValueError("a session needs ≥ 2 samples of equally long t and %MVC")
        if rt.ndim != 1 or rb.shape != rt.shape or rt.size == 0:
            raise ValueError("a session needs ≥ 1 rating with one time stamp each")
        if np.any(~np.isfinite(rb)) or np.any(rb < 0) or np.any(rb > 10):
            raise ValueError("Borg CR10 ratings must lie in [0, 10]")
        if np.any(rt < t[0]) or np.any(rt > t[-1]):
            raise ValueError(f"rating times must lie within the recording [{t[0]}, {t[-1]}] s")
        return Session(t, tl, rt, rb)


@dataclass(frozen=True)
class FitResult:
    F: float
    R: float
    rmse: float
    evaluations: int


def _resample(s: Session, block_s: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Average TL over blocks of ``block_s`` seconds; sample 0 stays the initial instant."""
    if block_s <= 0.0:
        return s.t, s.mvc_pct
    t, tl = s.t[1:], s.mvc_pct[1:]
    idx = np.floor((t - s.t[0]) / block_s).astype(np.int64)
    change = np.flatnonzero(np.diff(idx)) + 1
    starts = np.r_[0, change]
    means = np.add.reduceat(tl, starts) / np.diff(np.r_[starts, t.size])
    # Each block's mean load acts over the interval that ends at the block's last time stamp.
    t_end = t[np.r_[change - 1, t.size - 1]]
    return np.r_[s.t[0], t_end], np.r_[s.mvc_pct[0], means]


def session_errors(sessions: Sequence[Session], F: ArrayLike, R: ArrayLike,
                   resample_s: float = 0.5, step_s: float = 0.5) -> NDArray[np.float64]:
    """RMSE (k,) of φ(M_F) against the ratings for k pairs (F, R), pooled over the sessions."""
    F, R = np.atleast_1d(np.asarray(F, float)), np.atleast_1d(np.asarray(R, float))
    sq = np.zeros(F.size)
    n = 0
    for s in sessions:
        t, tl = _resample(s, resample_s)
        mf = simulate_batch(t, tl, F, R, max_step_s=step_s)
        pred = np.empty((s.rating_t.size, F.size))
        for j in range(F.size):
            pred[:, j] = np.interp(s.rating_t, t, mf[:, j])
        sq += np.sum((PHI_SLOPE * pred - s.rating[:, None]) ** 2, axis=0)
        n += s.rating_t.size
    return np.sqrt(sq / n)


def fit_fr(
    sessions: Sequence[Session],
    f_bounds: tuple[float, float] = F_BOUNDS,
    r_bounds: tuple[float, float] = R_BOUNDS,
    coarse: int = 16,
    tol_log: float = 1e-3,
    max_iter: int = 80,
    resample_s: float = 0.5,
) -> FitResult:
    """Bounded minimisation of the rating RMSE over (F, R) (see module docstring)."""
    if not sessions:
        raise ValueError("need at least one session to fit")
    for lo, hi, name in ((*f_bounds, "F"), (*r_bounds, "R")):
        if not 0.0 < lo < hi:
            raise ValueError(f"{name} bounds must satisfy 0 < low < high, got ({lo}, {hi})")
    step_s = resample_s if resample_s > 0 else 0.5
    # Resample once: every evaluation below reuses the block-averaged series.
    blocks = [Session(*_resample(s, resample_s), s.rating_t, s.rating) for s in sessions]
    lo = np.log(np.array([f_bounds[0], r_bounds[0]]))
    hi = np.log(np.array([f_bounds[1], r_bounds[1]]))

    def cost(points: NDArray[np.float64]) -> NDArray[np.float64]:
        e = np.exp(points)
        return session_errors(blocks, e[:, 0], e[:, 1], resample_s=0.0, step_s=step_s)

    gf, gr = np.meshgrid(np.linspace(lo[0], hi[0], coarse), np.linspace(lo[1], hi[1], coarse), indexing="ij")
    grid = np.column_stack([gf.ravel(), gr.ravel()])
    values = cost(grid)
    evals = values.size
    j = int(np.argmin(values))
    x, fx = grid[j], float(values[j])
    # Pattern search (compass + diagonal poll, all polled points simulated in one batch).
    step = max_step = (hi - lo) / (coarse - 1)
    dirs = np.array([[1, 0], [-1, 0], [0, 1], [0, -1], [1, 1], [1, -1], [-1, 1], [-1, -1]], dtype=float)
    for _ in range(max_iter):
        if np.all(step < tol_log):
            break
        poll = np.clip(x + dirs * step, lo, hi)
        pv = cost(poll)
        evals += pv.size
        k = int(np.argmin(pv))
        if pv[k] < fx - 1e-12:
            x, fx = poll[k], float(pv[k])
            step = np.minimum(step * 2.0, max_step)  # a successful poll expands, as in GPS
        else:
            step = step / 2.0
    F, R = np.exp(x)
    return FitResult(F=float(F), R=float(R), rmse=fx, evaluations=evals)


class FitOptions(TypedDict, total=False):
    """Keyword options of :func:`fit_fr` that :func:`leave_one_out` passes through."""

    f_bounds: tuple[float, float]
    r_bounds: tuple[float, float]
    coarse: int
    tol_log: float
    max_iter: int
    resample_s: float


@dataclass(frozen=True)
class LOOFold:
    left_out: int
    F: float
    R: float
    train_rmse: float
    test_rmse: float


def leave_one_out(sessions: Sequence[Session], **fit_kwargs: Unpack[FitOptions]) -> list[LOOFold]:
    """Jang's leave-one-out cross-validation: fit on all sessions but one, test on that one."""
    if len(sessions) < 2:
        raise ValueError("leave-one-out needs at least two sessions")
    folds = []
    for i in range(len(sessions)):
        train = [s for j, s in enumerate(sessions) if j != i]
        res = fit_fr(train, **fit_kwargs)
        test = float(session_errors([sessions[i]], res.F, res.R, fit_kwargs.get("resample_s", 0.5))[0])
        folds.append(LOOFold(i, res.F, res.R, res.rmse, test))
    return folds
