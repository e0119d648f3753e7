"""MediaPipe Pose world landmarks → Kinect v2-style joints (pure numpy; mediapipe is not imported).

MediaPipe Pose (BlazePose, 33 landmarks) reports ``pose_world_landmarks`` in metres with the origin
between the hips, x to the image's right, y **down**, z away from the camera, and a ``visibility``
in [0, 1] per landmark. Kinect v2 camera space (the frame of CuffGuard's recordings and skeleton
messages, docs/recordings.md) has +x to the sensor's left (the right of a subject facing it), y up,
z away from the sensor. So (x, y, z)_Kinect = (−x, −y, z)_MediaPipe, a rotation by π about z (no
mirror). The origin stays between the hips; the analysis uses only relative vectors and "up".

Joints (MediaPipe landmark indices; "Left" is the subject's left in both):

=====================  ================================================================
Kinect joint            from MediaPipe
=====================  ================================================================
Shoulder/Elbow/Wrist    11/13/15 (left), 12/14/16 (right)
Hand                    mean of wrist, pinky (17/18) and index (19/20): the palm centre,
                        where Kinect v2 puts its Hand joint
HandTip, Thumb          index 19/20, thumb 21/22
Hip/Knee/Ankle/Foot     23/25/27/31 (left), 24/26/28/32 (right)
SpineShoulder           mean of the shoulders 11, 12
SpineBase               mean of the hips 23, 24
SpineMid                mean of SpineShoulder and SpineBase
Head                    mean of the ears 7, 8
Neck                    SpineShoulder + ¼ (Head − SpineShoulder)
=====================  ================================================================

Confidence of a joint = the visibility of its landmark; of a derived joint the smallest visibility
among the landmarks it is made of. Positions are never altered or filled in: a consumer applies
its own confidence threshold. Accuracy limits: see docs/recordings.md ("Webcam").
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from cuffguard.recordings.skeleton_io import KINECT_V2_JOINTS

N_LANDMARKS = 33
#: Kinect joint → MediaPipe landmark indices averaged to make it.
_DIRECT: dict[str, tuple[int, ...]] = {
    "ShoulderLeft": (11,), "ShoulderRight": (12,), "ElbowLeft": (13,), "ElbowRight": (14,),
    "WristLeft": (15,), "WristRight": (16,), "HandLeft": (15, 17, 19), "HandRight": (16, 18, 20),
    "HandTipLeft": (19,), "HandTipRight": (20,), "ThumbLeft": (21,), "ThumbRight": (22,),
    "HipLeft": (23,), "HipRight": (24,), "KneeLeft": (25,), "KneeRight": (26,), "AnkleLeft": (27,),
    "AnkleRight": (28,), "FootLeft": (31,), "FootRight": (32,), "SpineShoulder": (11, 12),
    "SpineBase": (23, 24), "Head": (7, 8),
}
#: (x, y, z)_Kinect = (x, y, z)_MediaPipe · diag(−1, −1, 1).
_TO_KINECT = np.array([-1.0, -1.0, 1.0])


def kinect_joints_from_mediapipe(
    world: ArrayLike, visibility: ArrayLike
) -> tuple[tuple[str, ...], NDArray[np.float64], NDArray[np.float32]]:
    """Kinect v2 joint names (SDK order), positions (25, 3) [m] and confidences (25,) from MediaPipe
    world landmarks (33, 3) [m] and their visibilities (33,)."""
    w = np.asarray(world, dtype=float)
    vis = np.asarray(visibility, dtype=float)
    if w.shape != (N_LANDMARKS, 3) or vis.shape != (N_LANDMARKS,):
        raise ValueError(f"need (33, 3) world landmarks and (33,) visibilities, got {w.shape} and {vis.shape}")
    k = w * _TO_KINECT
    pos: dict[str, NDArray[np.float64]] = {}
    conf: dict[str, float] = {}
    for name, idx in _DIRECT.items():
        pos[name] = k[list(idx)].mean(axis=0)
        conf[name] = float(vis[list(idx)].min())
    pos["SpineMid"] = 0.5 * (pos["SpineShoulder"] + pos["SpineBase"])
    conf["SpineMid"] = min(conf["SpineShoulder"], conf["SpineBase"])
    pos["Neck"] = pos["SpineShoulder"] + 0.25 * (pos["Head"] - pos["SpineShoulder"])
    conf["Neck"] = min(conf["SpineShoulder"], conf["Head"])
    positions = np.array([pos[j] for j in KINECT_V2_JOINTS])
    confidence = np.clip(np.array([conf[j] for j in KINECT_V2_JOINTS], dtype=np.float32), 0.0, 1.0)
    return KINECT_V2_JOINTS, positions, confidence
