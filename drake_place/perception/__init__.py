"""Perception: from RGB-D images (or cloud files) to one point cloud per object and per area.

The steps, each a module, in the order data flows through them:

- `depth_to_cloud`: a depth image (+ colour, + renderer labels) to a `Cloud` in the world frame.
- `segmentation`: one cloud per object and per area, from the renderer's labels in simulation or
  by plane removal and Euclidean clustering for clouds without labels.
- `preprocessing`: voxel down-sampling, statistical outlier removal, normal estimation (open3d).
- `fusion`: several views of one thing registered in the world frame, duplicates removed.
- `registration`: ICP against a library of known objects ("object model known" mode).
- `model_points`: surface samples of a Drake model, as ICP targets and for measuring coverage.
- `perception_system`: the LeafSystem that does all of the above inside a station diagram.
- `perceive`: `PerceiveScenario`, what `drake-place perceive` calls: areas from the scene's own
  cameras (one view each), objects from 5-view scans of each object standing alone at a scan
  spot (top + 4 sides at 45 degrees), moved back to their start poses.
- `point_cloud_io`: reading and writing `.ply`, `.pcd` and `.npz` clouds.
"""

from drake_place import LazyExports

# Public name -> (module, attribute), imported on first use.
_EXPORTS = {
    "AREA": ("drake_place.perception.segmentation", "AREA"),
    "CameraView": ("drake_place.perception.perception_system", "CameraView"),
    "CameraViewOfSensor": ("drake_place.perception.perception_system", "CameraViewOfSensor"),
    "LabelSegmentMap": ("drake_place.perception.segmentation", "LabelSegmentMap"),
    "PerceptionSystem": ("drake_place.perception.perception_system", "PerceptionSystem"),
    "SegmentName": ("drake_place.perception.segmentation", "SegmentName"),
    "AddPerceptionSystem": ("drake_place.perception.perception_system", "AddPerceptionSystem"),
    "Cloud": ("drake_place.cloud", "Cloud"),
    "EstimateNormals": ("drake_place.perception.preprocessing", "EstimateNormals"),
    "OBJECT": ("drake_place.perception.segmentation", "OBJECT"),
    "PerceiveScenario": ("drake_place.perception.perceive", "PerceiveScenario"),
    "PerceivedScene": ("drake_place.perception.perception_system", "PerceivedScene"),
    "PreprocessConfig": ("drake_place.perception.preprocessing", "PreprocessConfig"),
    "ReadCloud": ("drake_place.perception.point_cloud_io", "ReadCloud"),
    "SampleModelSurface": ("drake_place.perception.model_points", "SampleModelSurface"),
    "Segment": ("drake_place.perception.segmentation", "Segment"),
    "StationCameraView": ("drake_place.perception.perception_system", "StationCameraView"),
    "SurveyCameras": ("drake_place.perception.perceive", "SurveyCameras"),
    "VoxelDownsample": ("drake_place.perception.preprocessing", "VoxelDownsample"),
    "WriteCloud": ("drake_place.perception.point_cloud_io", "WriteCloud"),
}

__all__ = sorted(_EXPORTS)

__getattr__, __dir__ = LazyExports(__name__, _EXPORTS)
