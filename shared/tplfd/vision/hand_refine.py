"""Second stage of the hand detector: the box re-measured at full resolution from the hand's colour.

The CNN (:mod:`tplfd.vision.hand_net`) sees the image at 320 px wide and places a box centre to
~3-4 px of its input (a few mm on the table).  The hand frame of section 3.3 is the centre of the
hand's box, so this stage measures the box itself: in a window around the coarse box, each pixel
is told hand or background by which of two colour models explains it better (a Gaussian in CIE Lab
fitted to a disc at the coarse centre, on the palm, and one fitted to the window's rim, outside the
hand); the box of the connected hand region holding that disc is the refined box.  A refined box
that disagrees with the coarse one (IoU below ``min_iou``) is dropped and the coarse box kept, so
the stage can only sharpen a detection, not move it to something else.
"""

from __future__ import annotations

import dataclasses

import cv2
import numpy as np

from tplfd.errors import InputError
from tplfd.vision.image import check_image

_RIDGE = 1.0   # added to the colour covariances (Lab units squared): flat or tiny samples stay invertible


@dataclasses.dataclass(frozen=True)
class HandRefineConfig:
    """Parameters of the box refinement (not in the paper, which takes YOLOv3's box as it is).

    margin : the window is the coarse box grown by this fraction of its longer side on every side
    core_radius : radius of the disc of hand colour at the coarse centre, fraction of the longer side
    min_samples : least pixels in the hand disc and in the background rim, else the coarse box stays
    min_iou : least IoU between the refined and the coarse box, else the coarse box stays
    """

    margin: float = 0.25
    core_radius: float = 0.065
    min_samples: int = 20
    min_iou: float = 0.5

    def __post_init__(self) -> None:
        if not 0.05 <= self.margin <= 2.0:
            raise InputError(f"margin must be in [0.05, 2], got {self.margin!r}")
        if not 0.01 <= self.core_radius <= 0.4:
            raise InputError(f"core_radius must be in [0.01, 0.4], got {self.core_radius!r}")
        if self.min_samples < 3:
            raise InputError(f"min_samples must be at least 3, got {self.min_samples!r}")
        if not 0.0 <= self.min_iou <= 1.0:
            raise InputError(f"min_iou must be in [0, 1], got {self.min_iou!r}")


def refine_hand_box(image: np.ndarray, box: np.ndarray, config: HandRefineConfig = HandRefineConfig()
                    ) -> np.ndarray:
    """The box of the hand's pixels around a coarse box; the coarse box if the hand is not found.

    image : array, shape (H, W, 3), uint8 BGR
    box : array, shape (4,)   coarse (u0, v0, u1, v1), image pixels, u1/v1 exclusive
    returns : array, shape (4,)   refined (u0, v0, u1, v1), same convention
    """
    check_image(image, "hand box refinement input")
    if image.ndim != 3 or image.shape[2] != 3:
        raise InputError(f"hand box refinement input must be a (H, W, 3) BGR image, got shape {image.shape}")
    box = np.asarray(box, dtype=float)
    if box.shape != (4,) or not np.all(np.isfinite(box)):
        raise InputError(f"box must be four finite numbers (u0, v0, u1, v1), got {box.tolist()!r}")
    H, W = image.shape[:2]
    side = max(box[2] - box[0], box[3] - box[1])
    grow = config.margin * side + 2.0
    a0, b0 = int(max(0, np.floor(box[0] - grow))), int(max(0, np.floor(box[1] - grow)))
    a1, b1 = int(min(W, np.ceil(box[2] + grow))), int(min(H, np.ceil(box[3] + grow)))
    if box[2] <= box[0] or box[3] <= box[1] or a1 - a0 < 3 or b1 - b0 < 3:
        return box                                    # no area to measure in
    lab = cv2.cvtColor(np.ascontiguousarray(image[b0:b1, a0:a1]), cv2.COLOR_BGR2LAB).astype(np.float64)
    vv, uu = np.mgrid[b0:b1, a0:a1] + 0.5            # pixel centres
    centre = (box[:2] + box[2:]) / 2
    core = (uu - centre[0]) ** 2 + (vv - centre[1]) ** 2 < (config.core_radius * side) ** 2
    rim_gap = 0.5 * grow                              # the rim starts half way out of the margin
    rim = ((uu < box[0] - rim_gap) | (uu > box[2] + rim_gap)
           | (vv < box[1] - rim_gap) | (vv > box[3] + rim_gap))
    if core.sum() < config.min_samples or rim.sum() < config.min_samples:
        return box
    pixels = lab.reshape(-1, 3)
    hand = _neg_log_likelihood(pixels, lab[core]) < _neg_log_likelihood(pixels, lab[rim])
    hand = hand.reshape(core.shape).astype(np.uint8)
    _, labels, stats, _ = cv2.connectedComponentsWithStats(hand, connectivity=4)
    in_core = labels[core & (hand > 0)]
    if in_core.size == 0:
        return box
    x, y, w, h = stats[np.bincount(in_core).argmax(), :4]
    refined = np.array([a0 + x, b0 + y, a0 + x + w, b0 + y + h], dtype=float)
    return refined if box_iou(refined, box) >= config.min_iou else box


def _neg_log_likelihood(x: np.ndarray, sample: np.ndarray) -> np.ndarray:
    """-log N(x; mean, cov of ``sample``) up to a shared constant.  x (N, 3), sample (M, 3) -> (N,)."""
    mean = sample.mean(axis=0)
    cov = np.cov(sample.T) + _RIDGE * np.eye(3)
    d = x - mean
    return 0.5 * np.einsum("ni,ij,nj->n", d, np.linalg.inv(cov), d) + 0.5 * np.linalg.slogdet(cov)[1]


def box_iou(a: np.ndarray, b: np.ndarray) -> float:
    """Intersection over union of two boxes (u0, v0, u1, v1), shape (4,) each."""
    w = max(0.0, min(a[2], b[2]) - max(a[0], b[0]))
    h = max(0.0, min(a[3], b[3]) - max(a[1], b[1]))
    inter = w * h
    union = (a[2] - a[0]) * (a[3] - a[1]) + (b[2] - b[0]) * (b[3] - b[1]) - inter
    return inter / union if union > 0 else 0.0
