"""Candidate frames (task parameters) from features tracked across the demonstrations (section 3.3)."""

from __future__ import annotations

import dataclasses

import numpy as np

from tplfd.errors import InputError
from tplfd.vision.camera import Camera
from tplfd.vision.features import Features


@dataclasses.dataclass(frozen=True)
class CandidateFrames:
    """P candidate frames seen in M demonstrations, on the table plane.

    Parameters
    ----------
    pos : ndarray, shape (M, P, 2)
        Frame origins b_{i,m} on the table, m (robot base frame).
    ang : ndarray, shape (M, P)
        Frame orientations alpha_{i,m} on the table, rad (A = rot(alpha)).
    conf : ndarray, shape (P,)
        Detection confidence (mean detector response).
    oriented : ndarray of bool, shape (P,)
        False for frames without an orientation (hands).
    descriptors : ndarray, shape (P, L)
        Descriptor of each frame in the reference demonstration.
    """

    pos: np.ndarray
    ang: np.ndarray
    conf: np.ndarray
    oriented: np.ndarray
    descriptors: np.ndarray

    def __len__(self) -> int:
        return self.pos.shape[1]


def candidate_frames(features_list: list[Features], tracks: np.ndarray, camera: Camera,
                     reference: int = 0) -> CandidateFrames:
    """Turn tracked keypoints into frames on the table, mapping orientations through the camera.

    Parameters
    ----------
    features_list : list of Features
        M, one per demonstration image.
    tracks : ndarray of int, shape (P, M)
        From :func:`tplfd.vision.matching.match_across`.
    camera : Camera
        The images' camera model (pixels to table).
    reference : int
        The demonstration whose descriptors the frames keep.

    Returns
    -------
    CandidateFrames
        P frames, all oriented.

    Raises
    ------
    InputError
        If ``tracks`` is not of shape (P >= 1, M).
    """
    tracks = np.asarray(tracks)
    if tracks.ndim != 2 or tracks.shape[1] != len(features_list) or tracks.shape[0] == 0:
        raise InputError(f"tracks must have shape (P >= 1, M = {len(features_list)}), got {tracks.shape}")
    uv = np.stack([f.uv[tracks[:, m]] for m, f in enumerate(features_list)])
    angle = np.stack([f.angle[tracks[:, m]] for m, f in enumerate(features_list)])
    m_count, p_count = tracks.shape[1], tracks.shape[0]
    flat_uv = uv.reshape(-1, 2)
    pos = camera.pixel_to_table(flat_uv).reshape(m_count, p_count, 2)
    ang = camera.angle_to_table(flat_uv, angle.reshape(-1)).reshape(m_count, p_count)
    response = np.stack([f.response[tracks[:, m]] for m, f in enumerate(features_list)])
    return CandidateFrames(pos=pos, ang=ang, conf=response.mean(axis=0), oriented=np.ones(p_count, dtype=bool),
                           descriptors=features_list[reference].descriptors[tracks[:, reference]])
