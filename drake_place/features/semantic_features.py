"""Semantic features of an object and a base (Sec. VII-B and Table IV of the paper): 801.

Per cloud (200): 3D Zernike descriptors (37, `zernike.py`), a bag of words over FPFH
signatures with a 100-word vocabulary (100, `FpfhVocabulary`), a colour histogram (46: 6 x 6
hue-saturation and 10-bin intensity), a curvature histogram (12) and the overall shape (5: the
covariance eigenvalues l1 >= l2 >= l3, l2 / l1 and l3 / l2). For the object O and the base B,
each group is given as O, B, O * B (elementwise) and min(O, B) (elementwise); then the base's
height above the ground (1): 4 x 200 + 1 = 801. They depend on the two clouds only, never on a
candidate's pose, so compute them once per object and per base (`CloudFeatures`) and combine.

Readings of the paper made here:

- Every cloud is centred on its centroid first (and rounded to 0.1 nm), so nothing depends on
  where it was observed, not even through the rounding of the subtraction.
- FPFH (Rusu et al. 2009) via open3d: normals from a hybrid radius search of
  `normal_radius_m` (oriented away from the cloud's centroid, so that their sign does not
  depend on the cloud's pose), signatures (33 values) over `feature_radius_m`. The vocabulary is
  k-means (scikit-learn) over the FPFH of up to `max_points_per_cloud` points drawn at random
  from each training cloud ("every point in our training set", subsampled to keep k-means
  tractable). A cloud's words: each point's nearest centre; the histogram is normalised to sum 1.
- Colour: HSV from the RGB of each point (hue and saturation in [0, 1], 6 x 6 bins); intensity
  is the mean of R, G and B over 255 (10 bins); each histogram sums to 1. A cloud without
  colours gives zeros.
- Curvature: PCL's "surface variation" l3 / (l1 + l2 + l3) of the covariance of each point's
  `curvature_neighbours` nearest neighbours (itself included), in [0, 1/3]; 12 equal bins over
  [0, 1/3], normalised to sum 1.
- Overall shape: the eigenvalues of the cloud's covariance (m^2) and their ratios l2 / l1 and
  l3 / l2 (as in the paper's text; 0 when the denominator is 0).
- The base's height above the ground: the median z of the base cloud minus `ground_z_m`, for a
  placing area; the paper gives it "only for placing areas", so it is 0 when the base is another
  object (`base_is_area=False`).
"""

from __future__ import annotations

import numpy as np
import open3d as o3d
from scipy.spatial import cKDTree
from sklearn.base import BaseEstimator, TransformerMixin
from sklearn.cluster import KMeans
from sklearn.utils.validation import check_is_fitted

from drake_place.cloud import Cloud, CloudError, LocalCovariances
from drake_place.features.zernike import DEFAULT_ORDER, ZernikeDescriptor, ZernikeNames

FPFH_SIZE = 33
GROUPS = ("zernike", "bow", "colour", "curvature", "shape")


def _Centred(cloud: Cloud, what: str, min_points: int = 5) -> np.ndarray:
    """The cloud's points relative to its centroid, rounded to 0.1 nm so that the rounding of
    the subtraction cannot flip a radius search or a nearest word when the cloud moves."""
    cloud.require_valid(what, min_points=min_points)
    xyz = np.round(cloud.xyz - cloud.xyz.mean(axis=0), 10)
    if not np.max(np.abs(xyz)) > 0:
        raise CloudError(f"{what}: degenerate, all points coincide")
    return xyz


def Fpfh(
    cloud: Cloud, *, normal_radius_m: float = 0.01, feature_radius_m: float = 0.025
) -> np.ndarray:
    """FPFH signatures (N, 33) of every point of the cloud (open3d)."""
    xyz = _Centred(cloud, "cloud")
    points = o3d.geometry.PointCloud()
    points.points = o3d.utility.Vector3dVector(xyz)
    points.estimate_normals(o3d.geometry.KDTreeSearchParamHybrid(radius=normal_radius_m, max_nn=30))
    normals = np.asarray(points.normals)
    outward = np.where(np.sum(normals * xyz, axis=1, keepdims=True) < 0, -1.0, 1.0)
    points.normals = o3d.utility.Vector3dVector(normals * outward)
    signatures = o3d.pipelines.registration.compute_fpfh_feature(
        points, o3d.geometry.KDTreeSearchParamHybrid(radius=feature_radius_m, max_nn=100)
    )
    return np.asarray(signatures.data).T.copy()


class FpfhVocabulary(TransformerMixin, BaseEstimator):
    """Bag-of-words vocabulary over FPFH signatures, learnt by k-means on training clouds.

    `fit(clouds)` learns `cluster_centers_` (n_words, 33); `transform(clouds)` returns each
    cloud's normalised word histogram (n_clouds, n_words). Deterministic for `random_state`."""

    def __init__(
        self,
        n_words: int = 100,
        *,
        normal_radius_m: float = 0.01,
        feature_radius_m: float = 0.025,
        max_points_per_cloud: int = 2000,
        random_state: int = 0,
    ):
        self.n_words = n_words
        self.normal_radius_m = normal_radius_m
        self.feature_radius_m = feature_radius_m
        self.max_points_per_cloud = max_points_per_cloud
        self.random_state = random_state

    def _Signatures(self, cloud: Cloud) -> np.ndarray:
        return Fpfh(
            cloud, normal_radius_m=self.normal_radius_m, feature_radius_m=self.feature_radius_m
        )

    def fit(self, clouds: list[Cloud], y=None) -> FpfhVocabulary:
        """Learns the vocabulary from the FPFH signatures of the training clouds."""
        if not len(clouds):
            raise ValueError("FpfhVocabulary.fit: needs at least one training cloud")
        rng = np.random.default_rng(self.random_state)
        samples = []
        for cloud in clouds:
            signatures = self._Signatures(cloud)
            if len(signatures) > self.max_points_per_cloud:
                pick = rng.choice(len(signatures), self.max_points_per_cloud, replace=False)
                signatures = signatures[np.sort(pick)]
            samples.append(signatures)
        samples = np.concatenate(samples)
        distinct = len(np.unique(np.round(samples, 9), axis=0))
        if distinct < self.n_words:
            raise ValueError(
                f"FpfhVocabulary.fit: {distinct} distinct FPFH signatures in the training clouds, "
                f"fewer than n_words = {self.n_words}"
            )
        kmeans = KMeans(n_clusters=self.n_words, n_init=3, random_state=self.random_state)
        self.cluster_centers_ = kmeans.fit(samples).cluster_centers_
        self.n_features_in_ = FPFH_SIZE
        return self

    def Histogram(self, cloud: Cloud) -> np.ndarray:
        """The cloud's normalised word histogram (n_words,)."""
        check_is_fitted(self, "cluster_centers_")
        words = cKDTree(self.cluster_centers_).query(self._Signatures(cloud))[1]
        return np.bincount(words, minlength=len(self.cluster_centers_)) / len(words)

    def transform(self, clouds: list[Cloud]) -> np.ndarray:
        return np.array([self.Histogram(cloud) for cloud in clouds])

    def get_feature_names_out(self, input_features=None) -> np.ndarray:
        check_is_fitted(self, "cluster_centers_")
        return np.array([f"bow_word{i}" for i in range(len(self.cluster_centers_))])


def RgbToHsv(rgb: np.ndarray) -> np.ndarray:
    """HSV (N, 3) in [0, 1] of 0-255 RGB colours (N, 3)."""
    c = np.asarray(rgb, dtype=np.float64) / 255.0
    value, low = c.max(axis=1), c.min(axis=1)
    span = value - low
    saturation = np.where(value > 0, span / np.where(value > 0, value, 1), 0.0)
    safe = np.where(span > 0, span, 1.0)
    r, g, b = c.T
    hue = np.where(
        value == r, (g - b) / safe, np.where(value == g, 2 + (b - r) / safe, 4 + (r - g) / safe)
    )
    hue = np.where(span > 0, np.mod(hue / 6.0, 1.0), 0.0)
    return np.column_stack([hue, saturation, value])


def ColourHistogram(cloud: Cloud) -> np.ndarray:
    """6 x 6 hue-saturation histogram (36, row-major in hue) and 10-bin intensity histogram,
    each summing to 1; zeros (46) without colours. A grey point (saturation in the lowest bin)
    has no meaningful hue: it counts 1/6 in each hue's lowest-saturation bin, so that a white
    plate's histogram does not hinge on the noise in its near-zero saturation."""
    if cloud.rgb is None or not len(cloud):
        return np.zeros(46)
    hsv = RgbToHsv(cloud.rgb)
    h = np.minimum((hsv[:, 0] * 6).astype(np.int64), 5)
    s = np.minimum((hsv[:, 1] * 6).astype(np.int64), 5)
    intensity = cloud.rgb.astype(np.float64).mean(axis=1) / 255.0
    i = np.minimum((intensity * 10).astype(np.int64), 9)
    n = len(cloud)
    grey = s == 0
    hue_saturation = np.bincount(h[~grey] * 6 + s[~grey], minlength=36).astype(np.float64)
    hue_saturation[0::6] += grey.sum() / 6.0
    return np.concatenate([hue_saturation / n, np.bincount(i, minlength=10) / n])


def SurfaceVariation(xyz: np.ndarray, neighbours: int = 20, chunk_points: int = 65_536):
    """PCL's curvature l3 / (l1 + l2 + l3) of each point's neighbourhood covariance (N,),
    `chunk_points` at a time (the memory of a floor's million neighbourhoods)."""
    out = np.empty(len(xyz))
    for first, part, _, covariance in LocalCovariances(xyz, neighbours, chunk_points):
        eig = np.linalg.eigvalsh(covariance)
        total = eig.sum(axis=1)
        out[first : first + len(part)] = np.where(
            total > 0, np.maximum(eig[:, 0], 0) / np.where(total > 0, total, 1), 0.0
        )
    return out


def CurvatureHistogram(xyz: np.ndarray, neighbours: int = 20) -> np.ndarray:
    """12-bin histogram of the surface variation over [0, 1/3], summing to 1."""
    curvature = SurfaceVariation(xyz, neighbours)
    bins = np.minimum((curvature * 36).astype(np.int64), 11)
    return np.bincount(bins, minlength=12) / len(xyz)


def OverallShape(xyz: np.ndarray) -> np.ndarray:
    """Covariance eigenvalues l1 >= l2 >= l3 (m^2) and l2 / l1, l3 / l2 (5,)."""
    eig = np.maximum(np.linalg.eigvalsh(np.cov(xyz.T, bias=True))[::-1], 0.0)
    r21 = eig[1] / eig[0] if eig[0] > 0 else 0.0
    r32 = eig[2] / eig[1] if eig[1] > 0 else 0.0
    return np.array([*eig, r21, r32])


def GroupSizes(order: int = DEFAULT_ORDER, n_words: int = 100) -> dict[str, int]:
    return {
        "zernike": len(ZernikeNames(order)),
        "bow": n_words,
        "colour": 46,
        "curvature": 12,
        "shape": 5,
    }


def _CloudNames(order: int, n_words: int) -> dict[str, list[str]]:
    return {
        "zernike": ZernikeNames(order),
        "bow": [f"bow_word{i}" for i in range(n_words)],
        "colour": [f"colour_hue{h}_saturation{s}" for h in range(6) for s in range(6)]
        + [f"colour_intensity{i}" for i in range(10)],
        "curvature": [f"curvature_bin{i}" for i in range(12)],
        "shape": [
            "shape_eigenvalue_1_m2",
            "shape_eigenvalue_2_m2",
            "shape_eigenvalue_3_m2",
            "shape_ratio_2_1",
            "shape_ratio_3_2",
        ],
    }


def feature_names(order: int = DEFAULT_ORDER, n_words: int = 100) -> list[str]:
    """Names of the semantic features in order (801 at the paper's sizes)."""
    names = []
    for group_names in _CloudNames(order, n_words).values():
        for role in ("object", "base", "product", "min"):
            names += [f"{name}_{role}" for name in group_names]
    return names + ["base_height_above_ground_m"]


class SemanticFeatureExtractor:
    """Computes the semantic features with a fitted `FpfhVocabulary`."""

    def __init__(
        self,
        vocabulary: FpfhVocabulary,
        *,
        zernike_order: int = DEFAULT_ORDER,
        zernike_grid_size: int = 64,
        curvature_neighbours: int = 20,
        ground_z_m: float = 0.0,
    ):
        check_is_fitted(vocabulary, "cluster_centers_")
        self.vocabulary = vocabulary
        self.zernike_order = zernike_order
        self.zernike_grid_size = zernike_grid_size
        self.curvature_neighbours = curvature_neighbours
        self.ground_z_m = ground_z_m

    @property
    def _sizes(self) -> dict[str, int]:
        return GroupSizes(self.zernike_order, len(self.vocabulary.cluster_centers_))

    def feature_names(self) -> list[str]:
        return feature_names(self.zernike_order, len(self.vocabulary.cluster_centers_))

    def CloudFeatures(self, cloud: Cloud, what: str = "cloud") -> np.ndarray:
        """The per-cloud features (200 at the paper's sizes): Zernike, words, colour,
        curvature, shape. Raises CloudError for an empty, non-finite or degenerate cloud."""
        xyz = _Centred(cloud, what)
        centred = Cloud(xyz, rgb=cloud.rgb)
        return np.concatenate(
            [
                ZernikeDescriptor(centred, self.zernike_order, self.zernike_grid_size),
                self.vocabulary.Histogram(centred),
                ColourHistogram(centred),
                CurvatureHistogram(xyz, self.curvature_neighbours),
                OverallShape(xyz),
            ]
        )

    def BaseHeight(self, base_cloud: Cloud, base_is_area: bool = True) -> float:
        """Median z of the base above `ground_z_m` for an area; 0 for an object base."""
        base_cloud.require_valid("base cloud")
        return float(np.median(base_cloud.xyz[:, 2]) - self.ground_z_m) if base_is_area else 0.0

    def Combine(
        self, object_features: np.ndarray, base_features: np.ndarray, base_height_m: float
    ) -> np.ndarray:
        """The 801 features from the two per-cloud vectors and the base's height."""
        parts, start = [], 0
        for size in self._sizes.values():
            o = object_features[start : start + size]
            b = base_features[start : start + size]
            parts += [o, b, o * b, np.minimum(o, b)]
            start += size
        return np.concatenate(parts + [[base_height_m]])

    def Compute(self, object_cloud: Cloud, base_cloud: Cloud, *, base_is_area: bool = True):
        """The semantic features (801,) of placing `object_cloud` on `base_cloud`."""
        return self.Combine(
            self.CloudFeatures(object_cloud, "object cloud"),
            self.CloudFeatures(base_cloud, "base cloud"),
            self.BaseHeight(base_cloud, base_is_area),
        )
