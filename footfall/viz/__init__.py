"""footfall's browser viewer over viser (the optional ``[viz]`` extra; nothing else imports viser).

Layers: ``geometry`` and ``timeline`` are pure numpy (tested without a browser); ``walk`` holds
the plain data drawn; ``scene`` maps it onto viser nodes; ``viewer`` + ``panel`` are the live
app (bounded buffers, display-rate drawing, GUI); ``static`` writes a self-contained page.
"""

from footfall.viz.timeline import Playback, Pose, Track
from footfall.viz.walk import StepsView, WalkData, poses_from_frames, steps_from_footsteps, steps_from_rows

__all__ = ["Playback", "Pose", "StepsView", "Track", "WalkData", "poses_from_frames",
           "steps_from_footsteps", "steps_from_rows"]
