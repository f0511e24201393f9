"""tplfd.vision: visual frames of the demonstrations and their localisation in new scenes (pure; no bus).

    config = VisionConfig(detector="sift")
    features = [detect_features(image, config, source=name) for name, image in images]
    tracks = match_across(features, config)                       # (P, M)
    frames = candidate_frames(features, tracks, camera)           # pos (M, P, 2), ang (M, P), ...
    model = build_object_model(features, tracks, members, lead, camera, config)
    pos, ang, n_inliers = locate(model, detect_features(new_image, config, "new"), camera, config)
    hand = best_hand_frame(make_hand_detector(config.hand_detector, config).detect(image), camera)
"""

from tplfd.lazy import lazy_exports

# The public names by the module that defines them, imported on first use (tplfd.lazy).
EXPORTS = {
    "tplfd.vision.camera": ("Camera", "top_view_camera"),
    "tplfd.vision.config": ("VisionConfig",),
    "tplfd.vision.features": ("DETECTORS", "Features", "detect_features", "register_detector"),
    "tplfd.vision.frames": ("CandidateFrames", "candidate_frames"),
    "tplfd.vision.matching": ("match_across", "match_pair"),
    "tplfd.vision.object_model": (
        "ObjectModel", "build_object_model", "build_object_models", "fitted_lead_poses", "locate"),
    "tplfd.vision.hands": (
        "HAND_DETECTORS", "HandDetection", "HandDetector", "best_hand", "best_hand_frame",
        "make_hand_detector", "register_hand_detector"),
}
__all__ = [name for names in EXPORTS.values() for name in names]
__getattr__, __dir__ = lazy_exports(__name__, EXPORTS)
