"""Shoulder angles of a lone skeleton frame, for the device hub's live view (``device_state``).

Stateless (no axial-rotation carry-over across straight-elbow frames) and without knowing the
patient: the right arm when its joints are tracked, else the left. A session uses
:class:`~cuffguard.session.camera_stage.CameraStage` instead, with the patient's side.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from cuffguard.biomech.camera_stream import frame_joints
from cuffguard.biomech.skeleton_model_angles import skeleton_to_model_q
from cuffguard.bus import codec
from cuffguard.bus.messages import Skeleton


def skeleton_preview_angles(msg: Skeleton, min_confidence: float = 0.5) -> NDArray[np.float64] | None:
    """(plane_elv, shoulder_elv, axial_rot) [rad] in the muscle model's coordinates, or None."""
    joints = frame_joints(list(msg.joints), codec.array(msg, "positions"), codec.array(msg, "confidence"),
                          min_confidence)
    for side in ("right", "left"):
        q = skeleton_to_model_q(joints, side)
        if q is not None:
            return q
    return None
