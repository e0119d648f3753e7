"""3D view of a session with viser: arm, robot, fatigue grid, trail and muscle lines (edge package).

Public API: :class:`VizServer` (the loopback viser server, tickets and update thread; imported on
first use, since viser is a heavy import), :class:`FrameSource` (what a view reads: a session runner),
:class:`ReviewSource` (stored samples, scrubbed in time) and :class:`SceneGeometry` (segment lengths,
side, robot set-up).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from cuffguard.viz.scene_geometry import RobotSetup, SceneGeometry
from cuffguard.viz.source import FrameSource, ReviewSource, scene_geometry_from

if TYPE_CHECKING:
    from cuffguard.viz.server import VizServer

__all__ = ["FrameSource", "ReviewSource", "RobotSetup", "SceneGeometry", "VizServer", "scene_geometry_from"]


def __getattr__(name: str) -> Any:
    if name == "VizServer":
        from cuffguard.viz.server import VizServer

        return VizServer
    raise AttributeError(name)
