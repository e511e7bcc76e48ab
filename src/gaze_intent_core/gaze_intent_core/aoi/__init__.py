"""AoI analysis (paper §3.3) and the eye-tracker device model, ROS-free.

- scene.py: ObjectDesc / SceneDesc, the scene as the analysis sees it
- mesh.py: triangle meshes of boxes, cylinders, disks and given meshes
- analysis.py: AoiAnalyzer.analyze(gaze_dir, scene) -> AoiResult (the feature vector of eq. 1),
  built on, in the data's order: grid.py (the view grid), object_geometry.py (per-geometry
  data), object_view.py (an object at a pose), raster.py (silhouettes to pixels), rays.py
  (ray/depth tests), occlusion.py (static scenery, objects among themselves), integration.py
  (the gaze density and its integral over the visible pixels)
- device.py: EyeTrackerModel, what a Pupil-Core-like tracker adds (rate, error, dropouts, latency)
"""
from .analysis import AoiAnalyzer, AoiResult, compute_aoi  # noqa: F401
from gaze_intent_core.device.tracker import (  # noqa: F401
    EyeInput, EyeTrackerConfig, EyeTrackerModel, GazeSampleData)
from .scene import AoiInputError, ObjectDesc, SceneDesc  # noqa: F401
