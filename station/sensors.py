"""Sensors of the stations: a Kinect-like depth noise model and camera-mounting helpers.

The paper's robots saw the world through a Microsoft Kinect. Drake's `RgbdSensor` renders ideal
depth; `KinectDepthNoise` turns it into what a Kinect would report. `station.builder` inserts one
after every camera, so `CAM.depth_image` is the noisy image and `CAM.depth_image_ideal` the clean
one. The model, applied in this order to a depth image z(u, v) in metres:

1. Dropouts on grazing surfaces: the incidence angle theta between a pixel's viewing ray and the
   surface normal (from the ideal depth's finite differences) above `max_incidence_deg` returns
   nothing (the projected speckle pattern is lost).
2. Dropouts at object edges: pixels within `edge_band_px` of a depth jump larger than
   `edge_jump_ratio * z` (or of an invalid pixel) return nothing (the Kinect's mixed, shadowed
   pixels around silhouettes).
3. Lateral noise: each pixel reads the depth of a neighbour displaced by a rounded Gaussian shift
   with sigma_L(theta) = `lateral_sigma_px` + `lateral_angle_gain_px` * theta / (pi/2 - theta)
   pixels, clipped to `lateral_max_shift_px` (Nguyen, Izadi & Lovell 2012, eq. 2).
4. Axial noise: Gaussian along the ray with the Nguyen, Izadi & Lovell (2012, eq. 1) sigma
       sigma_z(z, theta) = a + b (z - c)^2 + g / sqrt(z) * theta^2 / (pi/2 - theta)^2  [m],
   a = `axial_sigma_m` = 0.0012, b = `axial_quadratic_per_m` = 0.0019, c = `axial_offset_m` =
   0.4, g = `axial_angle_gain_m` = 0.0001 (theta in rad, z in m).
5. Quantisation: a Kinect measures disparity d = f b / z (f the focal length in pixels, b =
   `baseline_m`) in steps of `disparity_step_px` (1/8 pixel), so depth comes in steps of
   dz = z^2 * step / (f b) (about 3 mm at 1 m, 2.6 cm at 3 m). Nguyen's sigma_z was measured on
   real, already quantised Kinect depth, so the Gaussian of step 4 is given the variance
   sigma_z^2 - dz^2 / 12 (never below zero): the output's total standard deviation is sigma_z.
6. Random dropouts with probability `random_dropout_probability` (0 by default).
7. The valid range: values outside the depth camera's [min, max] range become invalid.

Invalid pixels follow Drake's convention: 0 for "no return" and too close, +inf for too far.

Noise is a deterministic function of the camera's seed and the context's time: evaluating the same
context twice gives the same image, frames at different times get independent noise.
"""

import copy
import zlib
from collections.abc import Sequence
from dataclasses import dataclass, fields

import numpy as np
from pydrake.common.schema import Transform
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.framework import BasicVector, LeafSystem
from pydrake.systems.sensors import CameraConfig, CameraInfo, ImageDepth32F
from scipy.ndimage import binary_dilation


@dataclass
class KinectNoiseConfig:
    """Parameters of the Kinect depth noise model (the equations are in the module docstring)."""

    # Whether noise is applied at all; false makes `CAM.depth_image` equal to the ideal image.
    enabled: bool = True
    # Axial noise sigma_z = a + b (z - c)^2 + g / sqrt(z) theta^2 / (pi/2 - theta)^2: a (m).
    axial_sigma_m: float = 0.0012
    # b (1/m).
    axial_quadratic_per_m: float = 0.0019
    # c (m).
    axial_offset_m: float = 0.4
    # g (m^1.5); 0 ignores the incidence angle.
    axial_angle_gain_m: float = 0.0001
    # Lateral noise sigma_L = lateral_sigma_px + lateral_angle_gain_px theta / (pi/2 - theta) (px).
    lateral_sigma_px: float = 0.8
    lateral_angle_gain_px: float = 0.035
    # Largest lateral shift of a pixel (px).
    lateral_max_shift_px: int = 2
    # Projector-camera baseline b of the disparity measurement (m).
    baseline_m: float = 0.075
    # Disparity quantisation step (px); 0 turns quantisation off.
    disparity_step_px: float = 0.125
    # Surfaces seen at an incidence angle above this return nothing (deg).
    max_incidence_deg: float = 75.0
    # A depth jump between neighbouring pixels larger than this fraction of the depth is an edge.
    edge_jump_ratio: float = 0.02
    # Pixels within this many pixels of an edge (or of an invalid pixel) return nothing (px).
    edge_band_px: int = 1
    # Probability that any other pixel returns nothing.
    random_dropout_probability: float = 0.0


def ValidateNoiseConfig(config: KinectNoiseConfig, prefix: str = "sensor_noise") -> None:
    """Raises ValueError naming the field (`prefix.FIELD`) of `config` that is out of range."""

    def fail(name: str, expected: str) -> None:
        raise ValueError(f"field '{prefix}.{name}': {expected}, got {getattr(config, name)}")

    for f in fields(config):
        value = getattr(config, f.name)
        if f.name != "enabled" and (not np.isfinite(value) or value < 0):
            fail(f.name, "must be a finite number >= 0")
    if not 0 < config.max_incidence_deg <= 90:
        fail("max_incidence_deg", "must be in (0, 90]")
    if config.random_dropout_probability > 1:
        fail("random_dropout_probability", "must be at most 1")
    if config.baseline_m <= 0 and config.disparity_step_px > 0:
        fail("baseline_m", "must be > 0 when quantising disparity")


def CameraNoiseSeed(random_seed: int, camera_name: str) -> int:
    """The noise seed of one camera: stable across runs and platforms (CRC-32, not `hash`)."""
    return zlib.crc32(f"{random_seed}:{camera_name}".encode())


def AxialSigma(
    z_m: np.ndarray, theta_rad: np.ndarray | float, config: KinectNoiseConfig
) -> np.ndarray:
    """Nguyen, Izadi & Lovell's axial standard deviation sigma_z(z, theta) (m), in the dtype of
    `z_m` when it is a floating-point array."""
    z = np.asarray(z_m)
    z = z if np.issubdtype(z.dtype, np.floating) else z.astype(np.float64)
    theta = np.minimum(np.asarray(theta_rad, dtype=z.dtype), z.dtype.type(np.deg2rad(89.0)))
    sigma = config.axial_sigma_m + config.axial_quadratic_per_m * (z - config.axial_offset_m) ** 2
    if config.axial_angle_gain_m > 0:
        angle = theta**2 / (np.pi / 2 - theta) ** 2
        sigma = sigma + config.axial_angle_gain_m / np.sqrt(np.maximum(z, 1e-3)) * angle
    return sigma.astype(z.dtype, copy=False)


def QuantisationStep(z_m: np.ndarray, focal_px: float, config: KinectNoiseConfig) -> np.ndarray:
    """Depth step dz = z^2 * step / (f b) of the quantised disparity (m); 0 when off."""
    z = np.asarray(z_m)
    z = z if np.issubdtype(z.dtype, np.floating) else z.astype(np.float64)
    if config.disparity_step_px <= 0:
        return np.zeros_like(z)
    scale = config.disparity_step_px / (focal_px * config.baseline_m)
    return (z * z * scale).astype(z.dtype, copy=False)


@dataclass(frozen=True)
class _Intrinsics:
    """Focal lengths and principal point (px) of an image or of a crop of it."""

    fx: float
    fy: float
    cx: float
    cy: float

    @staticmethod
    def Of(camera_info: CameraInfo) -> "_Intrinsics":
        return _Intrinsics(
            camera_info.focal_x(),
            camera_info.focal_y(),
            camera_info.center_x(),
            camera_info.center_y(),
        )

    def Cropped(self, row0: int, col0: int) -> "_Intrinsics":
        return _Intrinsics(self.fx, self.fy, self.cx - col0, self.cy - row0)


def IncidenceAngles(depth_m: np.ndarray, camera_info: CameraInfo) -> np.ndarray:
    """The angle (rad, float32) between each pixel's viewing ray and the surface normal estimated
    from differences of `depth_m` (central; one-sided at the image border); NaN where the depth
    or a neighbour is invalid."""
    return _incidence_angles(np.asarray(depth_m), _Intrinsics.Of(camera_info))


def _incidence_angles(depth_m: np.ndarray, k: _Intrinsics) -> np.ndarray:
    z = np.where(np.isfinite(depth_m) & (depth_m > 0), depth_m, np.nan).astype(np.float32)
    h, w = z.shape
    a = ((np.arange(w, dtype=np.float32) - k.cx) / k.fx)[None]
    b = ((np.arange(h, dtype=np.float32) - k.cy) / k.fy)[:, None]
    x, y = a * z, b * z
    # Tangents along v (axis 0) and u (axis 1): central differences, one-sided at the border.
    dvx, dux = np.gradient(x)
    dvy, duy = np.gradient(y)
    dvz, duz = np.gradient(z)
    nx = duy * dvz - duz * dvy
    ny = duz * dvx - dux * dvz
    nz = dux * dvy - duy * dvx
    cos = np.abs(nx * x + ny * y + nz * z) / (
        np.sqrt((nx * nx + ny * ny + nz * nz) * (x * x + y * y + z * z)) + 1e-30
    )
    return np.arccos(np.minimum(cos, 1.0))


def _edge_mask(z: np.ndarray, valid: np.ndarray, config: KinectNoiseConfig) -> np.ndarray:
    """Valid pixels within `edge_band_px` of a depth jump or of an invalid pixel."""
    filled = np.where(valid, z, 0.0).astype(np.float32)
    edge = ~valid
    jump_u = np.abs(filled[:, 1:] - filled[:, :-1]) > config.edge_jump_ratio * np.minimum(
        filled[:, 1:], filled[:, :-1]
    )
    jump_v = np.abs(filled[1:] - filled[:-1]) > config.edge_jump_ratio * np.minimum(
        filled[1:], filled[:-1]
    )
    edge[:, 1:] |= jump_u
    edge[:, :-1] |= jump_u
    edge[1:] |= jump_v
    edge[:-1] |= jump_v
    if config.edge_band_px > 0:
        edge = binary_dilation(edge, iterations=int(config.edge_band_px))
    return edge & valid


def ApplyKinectNoise(
    depth_m: np.ndarray,
    camera_info: CameraInfo,
    depth_range_m: tuple[float, float],
    config: KinectNoiseConfig,
    rng: np.random.Generator,
) -> np.ndarray:
    """Returns a noisy copy (float32, H x W) of the ideal depth image `depth_m` (metres; 0 too
    close, inf too far), drawing every random number from `rng`. Only the bounding box of the
    valid pixels (with a margin) is processed; the rest is invalid and stays as it is."""
    z = np.array(depth_m, dtype=np.float32)
    valid = np.isfinite(z) & (z > 0)
    if not config.enabled or not np.any(valid):
        return z
    margin = int(config.lateral_max_shift_px) + int(config.edge_band_px) + 2
    rows, cols = np.nonzero(np.any(valid, axis=1))[0], np.nonzero(np.any(valid, axis=0))[0]
    r0, r1 = max(rows[0] - margin, 0), min(rows[-1] + margin + 1, z.shape[0])
    c0, c1 = max(cols[0] - margin, 0), min(cols[-1] + margin + 1, z.shape[1])
    k = _Intrinsics.Of(camera_info).Cropped(r0, c0)
    z[r0:r1, c0:c1] = _noisy(z[r0:r1, c0:c1], valid[r0:r1, c0:c1], k, depth_range_m, config, rng)
    return z


def _noisy(
    z: np.ndarray,
    valid: np.ndarray,
    k: _Intrinsics,
    depth_range_m: tuple[float, float],
    config: KinectNoiseConfig,
    rng: np.random.Generator,
) -> np.ndarray:
    """Steps 1-7 of the model on a (cropped) depth image with intrinsics `k`."""
    h, w = z.shape
    theta = _incidence_angles(z, k)
    known = np.isfinite(theta)
    theta = np.where(known, np.minimum(theta, np.float32(np.deg2rad(89.0))), np.float32(0.0))
    # 1-2. Dropouts on grazing surfaces and at edges, decided on the ideal geometry.
    drop = known & (theta > np.deg2rad(config.max_incidence_deg))
    drop |= _edge_mask(z, valid, config)
    # 3. Lateral noise: read a neighbour's depth.
    sigma_l = config.lateral_sigma_px + config.lateral_angle_gain_px * theta / (np.pi / 2 - theta)
    limit = int(config.lateral_max_shift_px)
    shifts = np.rint(rng.standard_normal((2, h, w), dtype=np.float32) * sigma_l)
    shifts = np.clip(shifts, -limit, limit).astype(np.intp)
    rows = np.clip(np.arange(h)[:, None] + shifts[0], 0, h - 1)
    cols = np.clip(np.arange(w)[None, :] + shifts[1], 0, w - 1)
    flat = rows * w + cols
    shifted = z.ravel()[flat]
    drop |= drop.ravel()[flat]
    ok = np.isfinite(shifted) & (shifted > 0)
    # 4. Axial noise whose total, with quantisation, has Nguyen's standard deviation.
    z_ok = np.where(ok, shifted, np.float32(1.0))
    step = QuantisationStep(z_ok, k.fx, config)
    sigma = AxialSigma(z_ok, theta, config)
    sigma = np.sqrt(np.maximum(sigma * sigma - step * step / 12, 0.0))
    noisy = z_ok + sigma * rng.standard_normal((h, w), dtype=np.float32)
    # 5. Quantisation in disparity.
    if config.disparity_step_px > 0:
        fb_steps = k.fx * config.baseline_m / config.disparity_step_px
        disparity = np.maximum(np.rint(fb_steps / np.maximum(noisy, 1e-3)), 1.0)
        noisy = (fb_steps / disparity).astype(np.float32)
    # 6. Random dropouts.
    if config.random_dropout_probability > 0:
        drop |= rng.random((h, w), dtype=np.float32) < config.random_dropout_probability
    # 7. The valid range.
    z_min, z_max = depth_range_m
    out = np.where(ok, noisy, shifted)
    out[ok & (noisy < z_min)] = 0.0
    out[ok & (noisy > z_max)] = np.inf
    out[drop] = 0.0
    return out.astype(np.float32, copy=False)


class KinectDepthNoise(LeafSystem):
    """Turns a rendered (ideal) depth image into what a Kinect would report.

    Input port:  `depth_image_ideal` (ImageDepth32F, m).
    Output port: `depth_image` (ImageDepth32F, m): 0 where there is no return or the surface is
    too close, +inf where it is too far.

    `camera_info` and `depth_range_m` are the depth camera's intrinsics and valid range; `seed`
    with the context's time seeds each frame's noise (see the module docstring for the model).
    The seed is a numeric parameter of the Context (`SetSeed`), so two Contexts of one diagram
    can see different noise.
    """

    def __init__(
        self,
        camera_info: CameraInfo,
        depth_range_m: tuple[float, float],
        config: KinectNoiseConfig,
        seed: int,
    ):
        super().__init__()
        ValidateNoiseConfig(config)
        self._camera_info = camera_info
        self._depth_range_m = (float(depth_range_m[0]), float(depth_range_m[1]))
        self._config = config
        self._seed = self.DeclareNumericParameter(BasicVector([float(int(seed))]))
        model = AbstractValue.Make(ImageDepth32F(camera_info.width(), camera_info.height()))
        self.DeclareAbstractInputPort(name="depth_image_ideal", model_value=model)
        self.DeclareAbstractOutputPort(
            name="depth_image",
            alloc=lambda: AbstractValue.Make(
                ImageDepth32F(camera_info.width(), camera_info.height())
            ),
            calc=self._CalcNoisyDepth,
        )

    def GetSeed(self, context) -> int:
        """The noise seed in `context` (this system's own Context)."""
        return int(context.get_numeric_parameter(self._seed).GetAtIndex(0))

    def SetSeed(self, context, seed: int) -> None:
        """Sets the noise seed in `context` (this system's own Context); 0 <= seed < 2^53."""
        context.get_mutable_numeric_parameter(self._seed).SetAtIndex(0, float(int(seed)))

    def _CalcNoisyDepth(self, context, output) -> None:
        ideal = self.get_input_port(0).Eval(context)
        frame_us = int(round(context.get_time() * 1e6))
        rng = np.random.default_rng([self.GetSeed(context), max(frame_us, 0)])
        noisy = ApplyKinectNoise(
            ideal.data[:, :, 0], self._camera_info, self._depth_range_m, self._config, rng
        )
        image = output.get_mutable_value()
        image.mutable_data[:, :, 0] = noisy


def LookAtPose(
    p_WC: Sequence[float], p_WT: Sequence[float], up_W: Sequence[float] = (0.0, 0.0, 1.0)
) -> RigidTransform:
    """X_WC of a camera at p_WC looking at the target point p_WT, in Drake's camera convention
    (+z along the optical axis, +x to the right of the image, +y down), with the world direction
    `up_W` pointing up in the image."""
    p_WC = np.asarray(p_WC, dtype=float)
    z_C = np.asarray(p_WT, dtype=float) - p_WC
    z_C /= np.linalg.norm(z_C)
    x_C = np.cross(z_C, np.asarray(up_W, dtype=float))
    if np.linalg.norm(x_C) < 1e-9:
        raise ValueError("LookAtPose: the up direction is parallel to the viewing direction")
    x_C /= np.linalg.norm(x_C)
    y_C = np.cross(z_C, x_C)
    return RigidTransform(RotationMatrix(np.column_stack([x_C, y_C, z_C])), p_WC)


def ScanViewPoses(
    p_WT: Sequence[float],
    distance_m: float,
    num_views: int = 5,
    elevation_deg: float = 45.0,
    azimuth_offset_deg: float = 0.0,
) -> list[RigidTransform]:
    """Camera poses X_WC looking at p_WT from `distance_m` away, as the paper's 5 Kinect views of
    each object: the first from straight above, the others from the sides, spread evenly in
    azimuth at `elevation_deg` above the horizontal (so the underneath stays unseen)."""
    if num_views < 1:
        raise ValueError(f"num_views: expected at least 1, got {num_views}")
    p_WT = np.asarray(p_WT, dtype=float)
    poses = [LookAtPose(p_WT + [0.0, 0.0, distance_m], p_WT, up_W=(1.0, 0.0, 0.0))]
    sides = num_views - 1
    elevation = np.deg2rad(elevation_deg)
    for k in range(sides):
        azimuth = np.deg2rad(azimuth_offset_deg) + 2 * np.pi * k / sides
        direction = np.array(
            [
                np.cos(elevation) * np.cos(azimuth),
                np.cos(elevation) * np.sin(azimuth),
                np.sin(elevation),
            ]
        )
        poses.append(LookAtPose(p_WT + distance_m * direction, p_WT))
    return poses


def WorldCameraConfig(template: CameraConfig, name: str, X_WC: RigidTransform) -> CameraConfig:
    """A copy of `template` named `name`, fixed in the world at X_WC (its optical frame)."""
    config = copy.deepcopy(template)
    config.name = name
    pose = Transform(X_WC)
    pose.base_frame = "world"
    config.X_PB = pose
    return config
