"""Matching features across all demonstrations (section 3.3).

Exhaustive nearest-neighbour search over descriptors, Lowe's ratio test, a mutual check, and a
geometric check: every match must belong to a group of matches that move together by one
similarity (an object moving between two demonstrations; the static table is one more group).
A feature of the reference demonstration becomes a track only if it is matched in every other.
"""

from __future__ import annotations

import numpy as np

from tplfd.errors import InputError
from tplfd.vision.config import VisionConfig
from tplfd.vision.features import Features
from tplfd.vision.geometry import Tolerance, motion_clusters, to_complex, wrap_angle


def descriptor_distances(desc_a: np.ndarray, desc_b: np.ndarray) -> np.ndarray:
    """All pairwise descriptor distances (exhaustive search).

    desc_a : array, shape (Na, L); desc_b : array, shape (Nb, L)
        float descriptors (L2) or uint8 packed bits (Hamming), both of the same kind
    returns : array, shape (Na, Nb), float32
    """
    if desc_a.dtype != desc_b.dtype or desc_a.shape[1] != desc_b.shape[1]:
        raise InputError(f"descriptors of different kinds cannot be matched: {desc_a.dtype}{desc_a.shape[1:]} "
                         f"vs {desc_b.dtype}{desc_b.shape[1:]} (same detector for all images?)")
    if desc_a.dtype == np.uint8:
        bits_a = np.unpackbits(desc_a, axis=1).astype(np.float32)
        bits_b = np.unpackbits(desc_b, axis=1).astype(np.float32)
        # Hamming distance = |a| + |b| - 2 a.b over bits
        return bits_a.sum(1)[:, None] + bits_b.sum(1)[None, :] - 2.0 * bits_a @ bits_b.T
    a = desc_a.astype(np.float32)
    b = desc_b.astype(np.float32)
    squared = (a * a).sum(1)[:, None] + (b * b).sum(1)[None, :] - 2.0 * a @ b.T
    return np.sqrt(np.maximum(squared, 0.0))


def nearest_neighbours(distances: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
    """The k nearest columns of each row.

    distances : array, shape (Na, Nb)
    returns : index, distance : arrays, shape (Na, min(k, Nb)), nearest first
    """
    k = min(k, distances.shape[1])
    index = np.argpartition(distances, k - 1, axis=1)[:, :k] if k < distances.shape[1] else \
        np.tile(np.arange(distances.shape[1]), (len(distances), 1))
    dist = np.take_along_axis(distances, index, axis=1)
    order = np.argsort(dist, axis=1, kind="stable")
    return np.take_along_axis(index, order, axis=1), np.take_along_axis(dist, order, axis=1)


def match_pair(a: Features, b: Features, config: VisionConfig) -> tuple[np.ndarray, np.ndarray]:
    """Descriptor matches between two images: nearest neighbour, ratio test, mutual check.

    Parameters
    ----------
    a, b : Features
        The two images' features.
    config : VisionConfig
        ``ratio`` and ``mutual``.

    Returns
    -------
    ia, ib : ndarray of int, shape (K,)
        Feature ``ia[k]`` of ``a`` matches ``ib[k]`` of ``b``.
    """
    if len(a) == 0 or len(b) == 0:
        return np.zeros(0, int), np.zeros(0, int)
    distances = descriptor_distances(a.descriptors, b.descriptors)
    index, dist = nearest_neighbours(distances, 2)
    ia = np.arange(len(a))
    ib = index[:, 0]
    keep = np.ones(len(a), dtype=bool)
    if dist.shape[1] == 2:
        keep &= dist[:, 0] <= config.ratio * dist[:, 1]
    if config.mutual:
        keep &= np.argmin(distances, axis=0)[ib] == ia
    return ia[keep], ib[keep]


def candidate_matches(desc_a: np.ndarray, desc_b: np.ndarray, k: int,
                      within: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Several candidate matches per feature, for a geometric fit to choose from (no ratio test).

    The k nearest neighbours in ``desc_b`` of each row of ``desc_a`` whose distance is within
    ``within`` times the nearest one: a symmetric part's twin features all stay candidates.

    desc_a : array, shape (Na, L); desc_b : array, shape (Nb, L)
    returns : ia, ib : arrays, shape (C,), int, sorted by ia;
        distinctiveness : array, shape (C,) -- distance / second-nearest distance (small is distinctive)
    """
    if len(desc_a) == 0 or len(desc_b) == 0:
        return np.zeros(0, int), np.zeros(0, int), np.zeros(0)
    index, dist = nearest_neighbours(descriptor_distances(desc_a, desc_b), k)
    keep = dist <= within * dist[:, :1] + 1e-9
    ia, slot = np.nonzero(keep)
    second = dist[:, 1] if dist.shape[1] > 1 else np.full(len(dist), np.inf)
    return ia, index[ia, slot], dist[ia, slot] / np.maximum(second[ia], 1e-9)


def geometric_check(a: Features, b: Features, ia: np.ndarray, ib: np.ndarray,
                    config: VisionConfig) -> np.ndarray:
    """Keep the matches that move together with others by one similarity of the image.

    ia, ib : arrays, shape (K,), int  matches from :func:`match_pair`
    returns : array, shape (K,), bool
    """
    tol = Tolerance(distance=config.geometric_threshold_px, angle=np.radians(config.angle_tolerance_deg),
                    scale=config.scale_tolerance)
    labels = motion_clusters(to_complex(a.uv[ia]), to_complex(b.uv[ib]),
                             wrap_angle(b.angle[ib] - a.angle[ia]), b.size[ib] / a.size[ia],
                             tol, config.min_cluster_size)
    return labels >= 0


def match_across(features_list: list[Features], config: VisionConfig, reference: int = 0) -> np.ndarray:
    """Features matched in every demonstration (descriptors, then a geometric check).

    Parameters
    ----------
    features_list : list of Features
        M >= 2, one per demonstration image.
    config : VisionConfig
        The matching and geometric-check settings.
    reference : int
        The demonstration whose features are tracked.

    Returns
    -------
    ndarray of int, shape (P, M)
        ``tracks[p, m]`` indexes tracked feature p in image m.

    Raises
    ------
    InputError
        For fewer than 2 images, a bad ``reference``, or no feature matched across all images
        (naming the image where the last ones were lost).
    """
    m_count = len(features_list)
    if m_count < 2:
        raise InputError(f"matching needs at least 2 demonstration images, got {m_count}")
    if not 0 <= reference < m_count:
        raise InputError(f"reference {reference} is not an image index in [0, {m_count})")
    ref = features_list[reference]
    tracks = np.full((len(ref), m_count), -1)
    tracks[:, reference] = np.arange(len(ref))
    alive = np.ones(len(ref), dtype=bool)
    for m, other in enumerate(features_list):
        if m == reference:
            continue
        ia, ib = match_pair(ref, other, config)
        ok = geometric_check(ref, other, ia, ib, config)
        tracks[ia[ok], m] = ib[ok]
        alive &= tracks[:, m] >= 0
        if not alive.any():
            raise InputError(f"no feature of {ref.source} is matched in {other.source} and all images "
                             f"before it ({config.detector}, ratio {config.ratio}, geometric check "
                             f"{config.geometric_threshold_px} px): the demonstrations share no visible "
                             "object, or the images are too different")
    return tracks[alive]
