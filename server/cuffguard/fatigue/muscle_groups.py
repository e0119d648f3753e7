"""Muscle-group fatigue and the thesis's per-bundle Peternel parameters.

Engbers 2025, Table II: capacity C = −F_max·10 s / ln(1 − 0.993) and recovery threshold
f_th = 0.1·F_max with F_max "the maximum exerted isometric force of the infraspinatus superior"
(1000 N) and "of the supraspinatus anterior" (550 N) from the shoulder model's source [27]: the
thesis tracked one bundle per group, Infraspinatus_S and Supraspinatus_A. Here those two bundles
keep the thesis's values and every other bundle its own maximum isometric force from the reference
model (``right_arm_GH_full_scaled_preservingMass_muscles.osim``: Infraspinatus_I 1037.4 N,
Supraspinatus_P 326.2 N; the tracked bundles are 967.4 N and 543.2 N there). Recovery rate
R = 0.5, slowdown k = 0.1, sample time 1/3 s. A group's fatigue is its most fatigued bundle by
default (MISSION, "Peternel fatigue model").
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from cuffguard.fatigue.peternel import PeternelParams
from cuffguard.muscles.groups import PROTECTED_GROUPS, group_indices

#: Thesis Table II reference forces [N] per group.
THESIS_F_MAX_N: dict[str, float] = {"infraspinatus": 1000.0, "supraspinatus": 550.0}
#: The bundle of each group whose force Table II names (and the thesis tracked).
THESIS_TRACKED_BUNDLE: dict[str, str] = {"infraspinatus": "Infraspinatus_S", "supraspinatus": "Supraspinatus_A"}
#: Maximum isometric forces [N] of the protected bundles in the reference model (.osim facts).
MODEL_F_MAX_N: dict[str, float] = {"Infraspinatus_I": 1037.4, "Infraspinatus_S": 967.4,
                                   "Supraspinatus_P": 326.2, "Supraspinatus_A": 543.2}

_REDUCERS: dict[str, Callable[[NDArray[np.float64]], float]] = {"max": np.max, "mean": np.mean, "min": np.min}


def _bundles(groups: Mapping[str, Sequence[str]]) -> tuple[str, ...]:
    return tuple(b for bundles in groups.values() for b in bundles)


def group_fatigue(v_per_muscle: ArrayLike, names: Sequence[str],
                  groups: Mapping[str, Sequence[str]] = PROTECTED_GROUPS, reduce: str = "max") -> dict[str, float]:
    """Fatigue per group from per-muscle fatigue ``v_per_muscle`` (aligned with ``names``)."""
    v = np.asarray(v_per_muscle, dtype=float)
    if v.shape != (len(names),):
        raise ValueError(f"v_per_muscle has shape {v.shape}, expected ({len(names)},)")
    if reduce not in _REDUCERS:
        raise ValueError(f"reduce must be one of {sorted(_REDUCERS)}, got {reduce!r}")
    idx = group_indices(tuple(names), {g: tuple(b) for g, b in groups.items()})
    return {g: float(_REDUCERS[reduce](v[i])) for g, i in idx.items()}


def thesis_params(groups: Mapping[str, Sequence[str]] = PROTECTED_GROUPS, names: Sequence[str] | None = None,
                  f_max_n: Mapping[str, float] | None = None, **overrides: float) -> PeternelParams:
    """Peternel parameters for ``names`` (default: every bundle of ``groups``, in order).

    The bundle Table II names gets the thesis's F_max, every other protected bundle the reference
    model's (:data:`MODEL_F_MAX_N`); any other muscle needs its F_max in ``f_max_n`` (which also
    overrides these, e.g. with a patient-scaled model's max isometric forces). ``overrides`` go to
    :meth:`PeternelParams.from_max_force` (t_end_s, threshold_fraction, recovery_n, slowdown, sample_time_s).
    """
    names = tuple(names) if names is not None else _bundles(groups)
    per_bundle = {b: MODEL_F_MAX_N[b] for bundles in groups.values() for b in bundles if b in MODEL_F_MAX_N}
    per_bundle.update({THESIS_TRACKED_BUNDLE[g]: THESIS_F_MAX_N[g] for g in groups if g in THESIS_F_MAX_N})
    per_bundle.update(f_max_n or {})
    missing = [n for n in names if n not in per_bundle]
    if missing:
        raise ValueError(f"no thesis F_max for {missing}: pass them in f_max_n")
    return PeternelParams.from_max_force([per_bundle[n] for n in names], **overrides)
