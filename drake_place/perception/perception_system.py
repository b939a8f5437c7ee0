"""`PerceptionSystem`: the cameras' images in, one cloud per object and per area out.

It sits in a diagram beside the station and is connected to the station's exported camera ports
by name (`AddPerceptionSystem`). For every camera it back-projects the depth image into W,
keeps the pixels whose label belongs to a wanted segment, down-samples each segment's points
and estimates their normals towards that camera; then it fuses each segment's views in W
(voxel filter), removes statistical outliers, and outputs the segments.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.systems.framework import Diagram, DiagramBuilder, LeafSystem
from pydrake.systems.sensors import (
    CameraInfo,
    ImageDepth32F,
    ImageLabel16I,
    ImageRgba8U,
)

from drake_place.perception.depth_to_cloud import DepthImageToCloud
from drake_place.perception.fusion import FuseViews
from drake_place.perception.preprocessing import (
    EstimateNormals,
    PreprocessConfig,
    RemoveStatisticalOutliers,
    VoxelDownsample,
)
from drake_place.perception.segmentation import AREA, Segment, SegmentName


@dataclass(frozen=True)
class CameraView:
    """One camera the perception system reads."""

    name: str  # The camera's name: its ports are NAME.depth_image etc.
    camera_info: CameraInfo  # Intrinsics of its depth camera.
    X_BD: RigidTransform  # The depth camera's optical frame D in the sensor body B.
    depth_range_m: tuple[float, float]  # Valid depth (m).
    # Names of the segments this camera contributes to; None: every segment it sees.
    segments: tuple[str, ...] | None = None


@dataclass(frozen=True)
class PerceivedScene:
    """The value of the `segments` output port."""

    segments: tuple[Segment, ...] = ()
    # Wanted segments seen by too few points to be reported.
    missing: tuple[str, ...] = field(default_factory=tuple)

    def Get(self, name: str) -> Segment:
        for segment in self.segments:
            if segment.name == name:
                return segment
        raise KeyError(f"no segment named '{name}' (have {[s.name for s in self.segments]})")


def StationCameraView(
    station_diagram: Diagram, camera: str, segments: Sequence[str] | None = None
) -> CameraView:
    """The CameraView of a station's camera `camera`, read from its RgbdSensor."""
    sensor = station_diagram.GetSubsystemByName(f"rgbd_sensor_{camera}")
    return CameraViewOfSensor(sensor, camera, segments)


def CameraViewOfSensor(sensor, name: str, segments: Sequence[str] | None = None) -> CameraView:
    """The CameraView of any RgbdSensor (e.g. one a user added with `ApplyCameraConfig`), to
    be read as camera `name`: connect the sensor's color, depth (32F), label and body-pose
    outputs to the PerceptionSystem's `NAME.color_image`, `NAME.depth_image`,
    `NAME.label_image` and `NAME.body_pose_in_world`. `segments`: those it contributes to."""
    depth = sensor.default_depth_render_camera()
    return CameraView(
        name=name,
        camera_info=depth.core().intrinsics(),
        X_BD=depth.core().sensor_pose_in_camera_body(),
        depth_range_m=(depth.depth_range().min_depth(), depth.depth_range().max_depth()),
        segments=None if segments is None else tuple(segments),
    )


class PerceptionSystem(LeafSystem):
    """Segmented, fused point clouds from RGB-D cameras.

    Input ports, for each camera CAM of `views`:
      `CAM.color_image` (ImageRgba8U), `CAM.depth_image` (ImageDepth32F, m),
      `CAM.label_image` (ImageLabel16I, renderer labels = body indices),
      `CAM.body_pose_in_world` (RigidTransform X_WB of the camera body).
    Output port:
      `segments` (abstract PerceivedScene): one Segment per object and per area of
      `segment_of_label` seen by at least `config.min_segment_points` points, in W.
    """

    def __init__(
        self,
        views: Sequence[CameraView],
        segment_of_label: Mapping[int, SegmentName],
        config: PreprocessConfig | None = None,
    ):
        super().__init__()
        self._views = tuple(views)
        self._segment_of_label = dict(segment_of_label)
        self._config = config or PreprocessConfig()
        self._segments: list[SegmentName] = list(dict.fromkeys(self._segment_of_label.values()))
        self._ports = {}
        for view in self._views:
            w, h = view.camera_info.width(), view.camera_info.height()
            self._ports[view.name] = (
                self.DeclareAbstractInputPort(
                    name=f"{view.name}.color_image",
                    model_value=AbstractValue.Make(ImageRgba8U(w, h)),
                ),
                self.DeclareAbstractInputPort(
                    name=f"{view.name}.depth_image",
                    model_value=AbstractValue.Make(ImageDepth32F(w, h)),
                ),
                self.DeclareAbstractInputPort(
                    name=f"{view.name}.label_image",
                    model_value=AbstractValue.Make(ImageLabel16I(w, h)),
                ),
                self.DeclareAbstractInputPort(
                    name=f"{view.name}.body_pose_in_world",
                    model_value=AbstractValue.Make(RigidTransform()),
                ),
            )
        self.DeclareAbstractOutputPort(
            name="segments",
            alloc=lambda: AbstractValue.Make(PerceivedScene()),
            calc=self._CalcSegments,
        )

    def _CalcSegments(self, context, output) -> None:
        per_segment: dict[SegmentName, list] = {s: [] for s in self._segments}
        for view in self._views:
            for segment, cloud in self._view_segments(context, view):
                per_segment[segment].append(cloud)
        segments, missing = [], []
        for segment, views in per_segment.items():
            voxel = (
                self._config.area_voxel_m if segment.kind == AREA else self._config.object_voxel_m
            )
            fused = FuseViews(views, voxel)
            fused = RemoveStatisticalOutliers(
                fused, self._config.outlier_neighbors, self._config.outlier_std_ratio
            )
            if len(fused) < self._config.min_segment_points:
                missing.append(segment.name)
                continue
            segments.append(Segment(segment.name, segment.kind, fused, num_views=len(views)))
        output.set_value(PerceivedScene(tuple(segments), tuple(missing)))

    def _view_segments(self, context, view: CameraView):
        """(segment, that segment's down-sampled points with normals) seen by one camera."""
        color_port, depth_port, label_port, pose_port = self._ports[view.name]
        X_WC = pose_port.Eval(context) @ view.X_BD
        cloud = DepthImageToCloud(
            depth_port.Eval(context).data,
            view.camera_info,
            X_WC,
            rgb=color_port.Eval(context).data,
            labels=label_port.Eval(context).data,
            depth_range_m=view.depth_range_m,
        )
        wanted = [s for s in self._segments if view.segments is None or s.name in view.segments]
        for segment in wanted:
            labels = [k for k, s in self._segment_of_label.items() if s == segment]
            mask = np.isin(cloud.labels, labels)
            if np.count_nonzero(mask) < 3:
                continue
            voxel = self._config.area_voxel_m if segment.kind == AREA else self._config.view_voxel_m
            points = VoxelDownsample(cloud.select(mask), voxel)
            points = EstimateNormals(
                points,
                self._config.normal_radius_m,
                self._config.normal_max_neighbors,
                p_WViewpoint=X_WC.translation(),
            )
            yield segment, points


def AddPerceptionSystem(
    builder: DiagramBuilder,
    station_system: Diagram,
    views: Sequence[CameraView],
    segment_of_label: Mapping[int, SegmentName],
    config: PreprocessConfig | None = None,
) -> PerceptionSystem:
    """Adds a PerceptionSystem to `builder` and connects it, by port name, to the cameras of
    `station_system` (a station diagram already added to `builder`)."""
    perception = builder.AddSystem(PerceptionSystem(views, segment_of_label, config))
    perception.set_name("perception")
    for view in views:
        for port in ("color_image", "depth_image", "label_image", "body_pose_in_world"):
            builder.Connect(
                station_system.GetOutputPort(f"{view.name}.{port}"),
                perception.GetInputPort(f"{view.name}.{port}"),
            )
    return perception
