"""tplfd.vision: visual frames of the demonstrations and their localisation in new scenes (pure; no bus).

    config = VisionConfig(detector="sift")
    features = [detect_features(image, config, source=name) for name, image in images]
    tracks = match_across(features, config)                       # (P, M)
    frames = candidate_frames(features, tracks, camera)           # pos (M, P, 2), ang (M, P), ...
    model = build_object_model(features, tracks, members, lead, camera, config)
    pos, ang, n_inliers = locate(model, detect_features(new_image, config, "new"), camera, config)
    hand = best_hand_frame(make_hand_detector(config.hand_detector, config).detect(image), camera)
"""

from tplfd.vision.camera import Camera, top_view_camera
from tplfd.vision.config import VisionConfig
from tplfd.vision.features import DETECTORS, Features, detect_features, register_detector
from tplfd.vision.frames import CandidateFrames, candidate_frames
from tplfd.vision.hands import (HAND_DETECTORS, HandDetection, HandDetector, best_hand, best_hand_frame,
                                make_hand_detector, register_hand_detector)
from tplfd.vision.matching import match_across, match_pair
from tplfd.vision.object_model import (ObjectModel, build_object_model, build_object_models, fitted_lead_poses,
                                       locate)

__all__ = [
    "Camera", "top_view_camera", "VisionConfig", "DETECTORS", "Features", "detect_features",
    "register_detector", "CandidateFrames", "candidate_frames", "match_across", "match_pair",
    "ObjectModel", "build_object_model", "build_object_models", "fitted_lead_poses", "locate", "HAND_DETECTORS", "HandDetection", "HandDetector",
    "best_hand", "best_hand_frame", "make_hand_detector", "register_hand_detector",
]
