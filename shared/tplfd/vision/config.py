"""The one configuration of the vision stage, with the paper's defaults (section 3.3, 3.7)."""

from __future__ import annotations

import dataclasses

from tplfd.errors import InputError


@dataclasses.dataclass(frozen=True)
class VisionConfig:
    """Features, matching across demonstrations, new-scene localisation and the hand detector.

    Parameters
    ----------
    detector : str
        A name in :data:`tplfd.vision.features.DETECTORS` ("sift", "orb", "akaze", or one
        registered by the user).
    max_features : int
        Keep at most this many keypoints per image, strongest response first.
    ratio : float
        In (0, 1]: Lowe ratio test of nearest-neighbour matching (best / second best distance).
    mutual : bool
        Keep a match only if it is the nearest neighbour both ways.
    geometric_threshold_px : float
        Pixels, the reprojection tolerance of the geometric check.
    angle_tolerance_deg, scale_tolerance : float
        How far a keypoint's own orientation (degrees, in (0, 90)) / size (relative, in (0, 1))
        may disagree with the fitted motion of its object.
    min_cluster_size : int
        Fewest matches moving together that pass the geometric check.
    object_radius_m : float
        m, how far from its tracked features an object model gathers more features.
    support_fraction : float
        In (0, 1]: an object model keeps a feature seen, rigidly placed, in at least this fraction
        of the demonstrations.
    locate_candidates : int
        Nearest neighbours of each model feature tried in a new image (more than one, so that a
        symmetric part's twin features compete in the fit instead of failing the ratio test).
    locate_ratio : float
        >= 1: keep a candidate whose descriptor distance is within this factor of the best.
    min_inliers : int
        Fewest model features a new-scene fit needs.
    ambiguity_fraction, ambiguity_margin : float, int
        A fit is rejected as ambiguous when a second, distinct pose has nearly as many inliers:
        best - second < max(margin, fraction * best). A part whose distinguishing features are
        fewer than ``fraction`` of its features (a nearly symmetric part) is reported ambiguous
        rather than risk a flipped localisation.
    max_hypotheses : int
        One-point fit hypotheses tried per object (the best descriptor matches).
    hand_detector : str
        A name in :data:`tplfd.vision.hands.HAND_DETECTORS`.
    hand_threshold : float
        Least confidence of a hand detection.

    Raises
    ------
    InputError
        Naming the field and the value, for an unknown detector or a value out of range.
    """

    detector: str = "sift"
    max_features: int = 3000
    ratio: float = 0.8
    mutual: bool = True
    geometric_threshold_px: float = 3.0
    angle_tolerance_deg: float = 20.0
    scale_tolerance: float = 0.25
    min_cluster_size: int = 2
    object_radius_m: float = 0.15
    support_fraction: float = 0.6
    locate_candidates: int = 3
    locate_ratio: float = 1.25
    min_inliers: int = 3
    ambiguity_fraction: float = 0.2
    ambiguity_margin: int = 2
    max_hypotheses: int = 500
    hand_detector: str = "cnn"
    hand_threshold: float = 0.5

    def __post_init__(self) -> None:
        from tplfd.vision.features import DETECTORS  # the registries import this module
        from tplfd.vision.hands import HAND_DETECTORS

        if self.detector not in DETECTORS:
            raise InputError(f"detector {self.detector!r} is unknown; choose one of {sorted(DETECTORS)}")
        if self.hand_detector not in HAND_DETECTORS:
            raise InputError(f"hand_detector {self.hand_detector!r} is unknown; choose one of "
                             f"{sorted(HAND_DETECTORS)}")
        _check(self.max_features >= 1, "max_features", self.max_features, "must be at least 1")
        _check(0.0 < self.ratio <= 1.0, "ratio", self.ratio, "must lie in (0, 1]")
        _check(self.geometric_threshold_px > 0, "geometric_threshold_px", self.geometric_threshold_px,
               "must be positive")
        _check(0.0 < self.angle_tolerance_deg < 90.0, "angle_tolerance_deg", self.angle_tolerance_deg,
               "must lie in (0, 90)")
        _check(0.0 < self.scale_tolerance < 1.0, "scale_tolerance", self.scale_tolerance, "must lie in (0, 1)")
        _check(self.min_cluster_size >= 1, "min_cluster_size", self.min_cluster_size, "must be at least 1")
        _check(self.object_radius_m > 0, "object_radius_m", self.object_radius_m, "must be positive")
        _check(0.0 < self.support_fraction <= 1.0, "support_fraction", self.support_fraction,
               "must lie in (0, 1]")
        _check(self.locate_candidates >= 1, "locate_candidates", self.locate_candidates, "must be at least 1")
        _check(self.locate_ratio >= 1.0, "locate_ratio", self.locate_ratio, "must be at least 1")
        _check(self.min_inliers >= 2, "min_inliers", self.min_inliers, "must be at least 2")
        _check(0.0 <= self.ambiguity_fraction < 1.0, "ambiguity_fraction", self.ambiguity_fraction,
               "must lie in [0, 1)")
        _check(self.ambiguity_margin >= 0, "ambiguity_margin", self.ambiguity_margin, "must be >= 0")
        _check(self.max_hypotheses >= 1, "max_hypotheses", self.max_hypotheses, "must be at least 1")
        _check(0.0 < self.hand_threshold < 1.0, "hand_threshold", self.hand_threshold, "must lie in (0, 1)")


def _check(ok: bool, name: str, value, problem: str) -> None:
    if not ok:
        raise InputError(f"VisionConfig.{name} = {value!r} {problem}")
