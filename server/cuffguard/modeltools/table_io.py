"""Read and write :class:`~cuffguard.muscles.table.GeometryTable` files (edge: file I/O).

Format: ``NAME.npz`` (arrays) next to ``NAME.json`` (metadata, content hash, provenance, licence).
The pose-dependent arrays are quantised to int16 per muscle and channel (offset + step; steps
50 µm for lengths, 10 µm for moment arms and 1e-3 (0.06°) for directions, or range/65534 if
coarser). The rounding error, half a step, is below the interpolation error measured in
docs/validation.md (moment arms: 5 µm vs 66 µm at the 95th percentile) and negligible
where it is used (lengths only enter the force–length curve: 25 µm is < 0.05 % of a fibre length;
directions only the 19° stability cone), delta-encoded along axial_rot (wrap-around int16 arithmetic, exactly
invertible) and byte-split (high and low bytes apart) so that deflate compresses them well.
The content hash is the SHA-256 of every stored array's bytes in key order; loading checks it.
"""

from __future__ import annotations

import hashlib
import io
import json
import os
import pathlib
from dataclasses import fields

import numpy as np

from cuffguard.muscles.table import GeometryTable, GlenoidParams, JointParams, SegmentParams

FORMAT = "cuffguard-muscle-table/1"
_QUANTISED = ("lengths", "moment_arms", "directions")
#: Quantisation steps [m, m, -]; see the module docstring for why they are safe.
QUANT_STEP = {"lengths": 5e-5, "moment_arms": 1e-5, "directions": 1e-3}
_PLAIN = ("f_max_n", "optimal_fiber_length_m", "tendon_slack_length_m", "pennation_rad",
          "check_q", "check_humerus_rotation", "check_gravity_torque_nm")
#: Optional plain arrays (tables written before they existed load without them).
_OPTIONAL = ("curve_norm_length", "active_force_length", "passive_force_length")


def default_table_path() -> pathlib.Path:
    """The committed table for the reference model (``server/cuffguard/data/muscles/``)."""
    return pathlib.Path(__file__).resolve().parent.parent / "data" / "muscles" / "shoulder_table.npz"


def _quantise(values: np.ndarray, step: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Byte-split delta-coded int16 codes, offsets and steps per trailing channel (muscle[, axis])."""
    lo = values.min(axis=(0, 1, 2))
    hi = values.max(axis=(0, 1, 2))
    scale = np.maximum((hi - lo) / 65534.0, step)
    codes = np.rint((values - lo) / scale - 32767.0).astype(np.int16)
    delta = codes.copy()
    delta[:, :, 1:] = np.diff(codes, axis=2)  # int16 wrap-around is undone exactly by cumsum
    planes = delta.view(np.uint8).reshape(*delta.shape, 2)
    return np.ascontiguousarray(np.moveaxis(planes, -1, 0)), lo, scale


def _dequantise(planes: np.ndarray, lo: np.ndarray, scale: np.ndarray) -> np.ndarray:
    delta = np.ascontiguousarray(np.moveaxis(planes, 0, -1)).view(np.int16)[..., 0]
    codes = np.cumsum(delta, axis=2, dtype=np.int16)
    return (codes.astype(np.float64) + 32767.0) * scale + lo


def _hash(arrays: dict[str, np.ndarray]) -> str:
    h = hashlib.sha256()
    for key in sorted(arrays):
        a = np.ascontiguousarray(arrays[key])
        h.update(key.encode())
        h.update(str(a.dtype).encode())
        h.update(str(a.shape).encode())
        h.update(a.tobytes())
    return h.hexdigest()


def _encode(table: GeometryTable) -> dict[str, np.ndarray]:
    arrays: dict[str, np.ndarray] = {"names": np.array(table.names)}
    for i, axis in enumerate(table.axes):
        arrays[f"axis{i}"] = np.asarray(axis, dtype=float)
    for key in _QUANTISED:
        arrays[f"{key}_q"], arrays[f"{key}_lo"], arrays[f"{key}_scale"] = _quantise(
            np.asarray(getattr(table, key), dtype=float), QUANT_STEP[key])
    for key in _PLAIN:
        arrays[key] = np.asarray(getattr(table, key), dtype=float)
    for key in _OPTIONAL:
        if np.size(getattr(table, key)):
            arrays[key] = np.asarray(getattr(table, key), dtype=float)
    for prefix, group in (("segments", table.segments), ("joint", table.joint), ("glenoid", table.glenoid)):
        for f in fields(group):
            value = getattr(group, f.name)
            arrays[f"{prefix}.{f.name}"] = np.array(value) if f.name == "names" else np.asarray(value, float)
    return arrays


def write_table(table: GeometryTable, path: str | os.PathLike, extra_metadata: dict | None = None) -> str:
    """Write ``path`` (.npz) and its .json sidecar; return the content hash."""
    path = pathlib.Path(path).with_suffix(".npz")
    arrays = _encode(table)
    digest = _hash(arrays)
    buf = io.BytesIO()
    np.savez_compressed(buf, **arrays)  # type: ignore[arg-type]  # numpy stubs type **kwds as allow_pickle: bool
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(buf.getvalue())
    meta = {"format": FORMAT, "content_hash": digest, **table.metadata, **(extra_metadata or {})}
    meta["muscles"] = list(table.names)
    meta["grid_shape"] = list(table.grid_shape)
    path.with_suffix(".json").write_text(json.dumps(meta, indent=2) + "\n")
    return digest


def load_table(path: str | os.PathLike | None = None) -> GeometryTable:
    """Load a table (default: the committed one); ValueError if missing, malformed or corrupted."""
    path = pathlib.Path(path) if path is not None else default_table_path()
    if not path.is_file():
        raise ValueError(f"no geometry table at {path}")
    meta_path = path.with_suffix(".json")
    meta = json.loads(meta_path.read_text()) if meta_path.is_file() else {}
    with np.load(path, allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files}
    digest = _hash(arrays)
    if meta.get("content_hash") not in (None, digest):
        raise ValueError(f"{path}: content hash {digest[:12]} does not match its metadata")
    try:
        def group(cls, prefix):
            kw = {f.name: arrays[f"{prefix}.{f.name}"] for f in fields(cls)}
            if "names" in kw:
                kw["names"] = tuple(str(s) for s in kw["names"])
            return cls(**kw)

        return GeometryTable(
            names=tuple(str(s) for s in arrays["names"]),
            axes=(arrays["axis0"], arrays["axis1"], arrays["axis2"]),
            **{k: _dequantise(arrays[f"{k}_q"], arrays[f"{k}_lo"], arrays[f"{k}_scale"]) for k in _QUANTISED},
            **{k: arrays[k] for k in _PLAIN},
            **{k: arrays[k] for k in _OPTIONAL if k in arrays},
            segments=group(SegmentParams, "segments"),
            joint=group(JointParams, "joint"),
            glenoid=group(GlenoidParams, "glenoid"),
            content_hash=digest,
            metadata=meta,
        )
    except KeyError as exc:
        raise ValueError(f"{path}: not a {FORMAT} file (missing {exc})") from exc


__all__ = ["default_table_path", "load_table", "write_table"]
