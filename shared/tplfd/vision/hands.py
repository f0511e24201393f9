"""Hand features (section 3.3): a hand detector giving boxes and confidences, the best hand per image.

One interface, :class:`HandDetector` (``detect(image) -> list[HandDetection]``), and a registry
:data:`HAND_DETECTORS` of factories, so a user can plug their own model
(``register_hand_detector("mine", factory)`` then ``VisionConfig(hand_detector="mine")``).

The shipped detector, "cnn", is a small fully convolutional net (:mod:`tplfd.vision.hand_net`)
trained on rendered hands by :mod:`tplfd.tools.train_hands`; its weights ``hand_detector.pt``
ship inside the package and nothing is ever downloaded.  Its boxes, found at 320 px wide, are then
re-measured at full resolution (:mod:`tplfd.vision.hand_refine`), as the hand frame is the box centre.  The paper uses YOLOv3; mediapipe 1.x
ships no model and ultralytics ships no weights, hence our own.
"""

from __future__ import annotations

import dataclasses
import functools
import pathlib
from typing import Callable, Protocol, Sequence

import numpy as np

from tplfd.errors import InputError
from tplfd.vision.camera import Camera
from tplfd.vision.config import VisionConfig
from tplfd.vision.hand_refine import HandRefineConfig, refine_hand_box
from tplfd.vision.image import check_image

DEFAULT_WEIGHTS = pathlib.Path(__file__).with_name("hand_detector.pt")


@dataclasses.dataclass(frozen=True)
class HandDetection:
    """One detected hand.

    Parameters
    ----------
    box : ndarray, shape (4,)
        (u0, v0, u1, v1) pixels of the image, u1 and v1 exclusive.
    confidence : float
        In [0, 1].
    """

    box: np.ndarray
    confidence: float

    @property
    def center(self) -> np.ndarray:
        """Centre of the box, pixels, shape (2,)."""
        return np.array([(self.box[0] + self.box[2]) / 2, (self.box[1] + self.box[3]) / 2])


class HandDetector(Protocol):
    """Anything that finds hands in an image."""

    def detect(self, image: np.ndarray) -> list[HandDetection]:
        """The hands in ``image``.

        Parameters
        ----------
        image : ndarray, shape (H, W, 3), uint8
            BGR.

        Returns
        -------
        list of HandDetection
            Those at least as confident as the detector's threshold.
        """


HAND_DETECTORS: dict[str, Callable[[VisionConfig], HandDetector]] = {}


def register_hand_detector(name: str, factory: Callable[[VisionConfig], HandDetector]) -> None:
    """Make ``factory(config)`` selectable as ``VisionConfig(hand_detector=name)``.

    Parameters
    ----------
    name : str
        The detector's name (replaces one of that name).
    factory : callable(VisionConfig) -> HandDetector
        Builds the detector (``hand_threshold`` is the config's).
    """
    HAND_DETECTORS[name] = factory


def make_hand_detector(name: str = "cnn", config: VisionConfig | None = None) -> HandDetector:
    """The registered hand detector ``name``.

    Parameters
    ----------
    name : str
        A name in :data:`HAND_DETECTORS`.
    config : VisionConfig or None
        Passed to the factory; None: ``VisionConfig()``.

    Returns
    -------
    HandDetector

    Raises
    ------
    InputError
        For an unknown name, listing the known ones.
    """
    if name not in HAND_DETECTORS:
        raise InputError(f"hand detector {name!r} is unknown; choose one of {sorted(HAND_DETECTORS)}")
    return HAND_DETECTORS[name](config if config is not None else VisionConfig())


def best_hand(detections: Sequence[HandDetection]) -> HandDetection | None:
    """The most confident detection (section 3.3: the others are ignored).

    Parameters
    ----------
    detections : sequence of HandDetection

    Returns
    -------
    HandDetection or None
        None if there is none.
    """
    return max(detections, key=lambda d: d.confidence, default=None)


def best_hand_frame(detections: Sequence[HandDetection], camera: Camera) -> tuple[np.ndarray, float, float] | None:
    """The best hand as an orientation-less frame on the table.

    Parameters
    ----------
    detections : sequence of HandDetection
        The hands found in an image.
    camera : Camera
        The image's camera model.

    Returns
    -------
    (ndarray, float, float) or None
        The box centre on the table (m, shape (2,)), the orientation 0.0 and the confidence;
        None if there is no detection.
    """
    hand = best_hand(detections)
    if hand is None:
        return None
    return camera.pixel_to_table(hand.center[None])[0], 0.0, float(hand.confidence)


class CnnHandDetector:
    """The shipped CNN hand detector: the net's boxes at 320 px, then each box re-measured at full
    resolution (:func:`tplfd.vision.hand_refine.refine_hand_box`).

    weights : path of a file written by :mod:`tplfd.tools.train_hands`
    threshold : least confidence of a detection
    refine : parameters of the second stage, None keeps the net's boxes as they are
    """

    def __init__(self, weights: str | pathlib.Path = DEFAULT_WEIGHTS, threshold: float = 0.5,
                 refine: HandRefineConfig | None = HandRefineConfig()) -> None:
        self.net = _load_net(str(weights))
        self.threshold = float(threshold)
        self.refine = refine

    def detect(self, image: np.ndarray) -> list[HandDetection]:
        """Hands in ``image`` (H, W, 3) uint8 BGR, best first."""
        import torch

        from tplfd.vision.hand_net import decode, to_input

        check_image(image, "hand detector input")
        if image.ndim != 3 or image.shape[2] != 3:
            raise InputError(f"hand detector input must be a (H, W, 3) BGR image, got shape {image.shape}")
        tensor, scale = to_input(image)
        with torch.no_grad():
            boxes, conf = decode(*self.net(tensor), self.threshold)
        H, W = image.shape[:2]
        boxes = np.clip(boxes / scale, 0, [W, H, W, H])
        if self.refine is not None:
            boxes = [refine_hand_box(image, box, self.refine) for box in boxes]
        return [HandDetection(box, float(c)) for box, c in zip(boxes, conf)]


@functools.lru_cache(maxsize=4)
def _load_net(weights: str):
    """Load (once per file) the net of a weights file; a missing or foreign file is an InputError."""
    import torch

    from tplfd.vision.hand_net import INPUT_WIDTH, STRIDE, HandNet

    path = pathlib.Path(weights)
    if not path.is_file():
        raise InputError(f"{path}: hand detector weights not found (train them with "
                         "`python -m tplfd.tools.train_hands --out PATH`)")
    try:
        data = torch.load(path, map_location="cpu", weights_only=True)
        if data.get("input_width") != INPUT_WIDTH or data.get("stride") != STRIDE:
            raise InputError(f"{path}: weights for input width {data.get('input_width')} / stride "
                             f"{data.get('stride')}, this code expects {INPUT_WIDTH} / {STRIDE}")
        net = HandNet()
        net.load_state_dict(data["state_dict"])
    except InputError:
        raise
    except Exception as error:  # torch raises many kinds on a corrupt file
        raise InputError(f"{path}: not a hand detector weights file: {error}") from None
    return net.eval()


register_hand_detector("cnn", lambda config: CnnHandDetector(threshold=config.hand_threshold))
