"""Finding a relevant object again in a new scene (section 3.7), robustly.

Few features survive matching across *all* demonstrations, so an object is not found by its
tracked frames alone.  :func:`build_object_model` gathers every demonstration feature that moves
rigidly with the object's group of redundant frames (seeded by the group's tracks, refined by a
rigid fit between demonstrations, kept if seen at the same place on the object in enough
demonstrations) and expresses them in the lead frame's coordinates.  Each demonstration's motion
is checked by the fit :func:`locate` uses, against the model of the other demonstrations, so that
tracks which hopped to the twin half of a nearly symmetric part are undone (or, where the other
demonstrations cannot tell the twins apart, reported).  :func:`locate` matches them
in a new image, fits one rigid motion of the table plane (one-point hypotheses from keypoint
orientations, local optimisation by pairs, least squares), rejects a fit that a distinct pose
explains nearly as well (a symmetric part, the mis-localisation of the paper's section 4.2), and
places the lead frame by the fit.

Poses on the table are complex numbers: a point z in lead-frame coordinates is at ``a z + b`` on
the table, ``|a| = 1``; the lead frame's origin is ``b`` and its orientation ``angle(a)``.
"""

from __future__ import annotations

import dataclasses
import logging
import math

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from tplfd.errors import FrameNotFoundError, InputError
from tplfd.vision.camera import Camera
from tplfd.vision.config import VisionConfig
from tplfd.vision.features import Features
from tplfd.vision.geometry import (MatchShapes, Tolerance, count_inliers, fit_motion, inlier_matrix,
                                   motion_clusters, motion_inliers, point_hypotheses, polish, refine,
                                   to_complex, wrap_angle)
from tplfd.vision.matching import candidate_matches, descriptor_distances, match_pair

log = logging.getLogger(__name__)

MODES_TRIED = 8            # distinct poses refined per object in a new scene
DISTINCT_FACTOR = 5.0      # two poses differ when they place a model feature this many tolerances apart


@dataclasses.dataclass(frozen=True)
class ObjectModel:
    """What is needed to find one relevant object again.

    Parameters
    ----------
    name : str
        How messages name it (e.g. "frame 12").
    detector : str
        The detector its descriptors come from.
    xy : ndarray, shape (K, 2)
        Model feature positions in the lead frame, m.
    ang : ndarray, shape (K,)
        Model feature orientations in the lead frame, rad.
    size : ndarray, shape (K,)
        Keypoint sizes, pixels.
    descriptors : ndarray, shape (K, L)
        The model features' descriptors.
    demo_poses : ndarray, shape (M, 3)
        The lead frame (x, y in m, angle in rad) on the plane of its features in each
        demonstration, by the rigid fit of the whole object.
    height : float
        m, that plane's height above the table (its features are back-projected there:
        tplfd.vision.heights).
    """

    name: str
    detector: str
    xy: np.ndarray
    ang: np.ndarray
    size: np.ndarray
    descriptors: np.ndarray
    demo_poses: np.ndarray
    height: float = 0.0

    def __len__(self) -> int:
        return len(self.xy)

    def to_dict(self) -> dict:
        """The model as plain JSON types.

        Returns
        -------
        dict
            Every field as lists, numbers and strings, and the descriptors' dtype.
        """
        return {"name": self.name, "detector": self.detector, "xy": self.xy.tolist(), "ang": self.ang.tolist(),
                "size": self.size.tolist(), "descriptor_dtype": self.descriptors.dtype.name,
                "descriptors": self.descriptors.tolist(), "demo_poses": self.demo_poses.tolist(),
                "height": float(self.height)}

    @classmethod
    def from_dict(cls, data: dict, source: str = "object model") -> "ObjectModel":
        """Inverse of :meth:`to_dict`.

        Parameters
        ----------
        data : dict
            :meth:`to_dict`'s output (parsed JSON).
        source : str
            Names the origin in error messages.

        Returns
        -------
        ObjectModel

        Raises
        ------
        InputError
            Naming ``source``, if a field is missing or an array is malformed.
        """
        keys = ("name", "detector", "xy", "ang", "size", "descriptor_dtype", "descriptors", "demo_poses")
        missing = [k for k in keys if not isinstance(data, dict) or k not in data]
        if missing:
            raise InputError(f"{source}: object model lacks {missing}")
        try:
            xy = np.asarray(data["xy"], dtype=float).reshape(-1, 2)
            ang = np.asarray(data["ang"], dtype=float)
            size = np.asarray(data["size"], dtype=float)
            descriptors = np.asarray(data["descriptors"], dtype=np.dtype(data["descriptor_dtype"]))
            demo_poses = np.asarray(data["demo_poses"], dtype=float).reshape(-1, 3)
            height = float(data.get("height", 0.0))
        except (TypeError, ValueError) as error:
            raise InputError(f"{source}: object model arrays are malformed: {error}") from None
        k = len(xy)
        if k == 0 or ang.shape != (k,) or size.shape != (k,) or descriptors.ndim != 2 or len(descriptors) != k:
            raise InputError(f"{source}: object model needs K >= 1 features with xy (K, 2), ang (K,), size (K,), "
                             f"descriptors (K, L); got {xy.shape}, {ang.shape}, {size.shape}, {descriptors.shape}")
        if not np.isfinite(height):
            raise InputError(f"{source}: object model height must be finite, got {height}")
        return cls(str(data["name"]), str(data["detector"]), xy, ang, size, descriptors, demo_poses, height)


def build_object_model(features_list: list[Features], tracks: np.ndarray, members: np.ndarray, lead: int,
                       camera: Camera, config: VisionConfig, name: str | None = None,
                       height: float = 0.0) -> ObjectModel:
    """Gather every demonstration feature that moves rigidly with a group of redundant frames.

    A demonstration whose tracks hopped to the twin half of a nearly symmetric part is placed by the
    model of the other demonstrations instead (see :func:`_consensus_motions`); one where that model
    is ambiguous keeps its tracked pose and is logged as a warning.

    Parameters
    ----------
    features_list, tracks
        As in :func:`tplfd.vision.frames.candidate_frames`.
    members : ndarray of int, shape (G,)
        The group's frames (rows of ``tracks``), lead included.
    lead : int
        The group's lead frame (a row of ``tracks``).
    camera : Camera
        The images' camera model.
    config : VisionConfig
        ``object_radius_m``, ``support_fraction`` and the fit's tolerances.
    name : str or None
        How messages name the object; None: "frame <lead>".
    height : float
        m, height of the object's features above the table: they are back-projected on that
        plane (tplfd.vision.heights infers it).

    Returns
    -------
    ObjectModel
        Its features in the lead frame's coordinates, and the lead frame's pose in each
        demonstration.

    Raises
    ------
    InputError
        If ``tracks``, ``members`` or ``lead`` are malformed.
    """
    tracks = np.asarray(tracks)
    members = np.unique(np.asarray(members, dtype=int))
    m_count = len(features_list)
    if tracks.ndim != 2 or tracks.shape[1] != m_count:
        raise InputError(f"tracks must have shape (P, M = {m_count}), got {tracks.shape}")
    if len(members) == 0 or members.min() < 0 or members.max() >= len(tracks):
        raise InputError(f"members {members.tolist()} must be non-empty rows of tracks (P = {len(tracks)})")
    if lead not in members:
        raise InputError(f"lead {lead} is not one of the group's members {members.tolist()}")
    name = f"frame {lead}" if name is None else name
    plane = camera.table_z + height
    z = [to_complex(camera.pixel_to_table(f.uv, plane)) for f in features_list]
    th = [camera.angle_to_table(f.uv, f.angle, plane) for f in features_list]
    tol = _table_tolerance(camera, features_list[0], config, plane)

    # The object's motion from demonstration 0 to each demonstration m: seeded by the group's tracks,
    # then refined on every feature matched between the two near the object (rigid fit on the table).
    lead_row = int(np.searchsorted(members, lead))
    seed = [_seed_motion(z, th, tracks[members], lead_row, m, tol) for m in range(m_count)]
    ref_members = z[0][tracks[members, 0]]
    region = [_near(_inverse(*seed[m][:2], z[m]), ref_members, config.object_radius_m) for m in range(m_count)]
    motion = [(1 + 0j, 0j)] + [_refine_motion(seed[m], features_list, z, th, region, tracks[lead], m, tol, config)
                               for m in range(1, m_count)]
    views = _Views(features_list, z, th, ref_members, tracks[members], tol, config)
    for m in range(m_count):
        views.place(m, motion[m])
    changed = _consensus_motions(views, name, camera, config, height)

    # The lead frame in object coordinates: its pose averaged over the demonstrations whose tracks the
    # consensus confirmed (a hopped lead keypoint sits on the twin place).
    trusted = np.flatnonzero(~changed) if not changed.all() else np.arange(m_count)
    lead_q = np.array([views.q[m][tracks[lead, m]] for m in trusted])
    lead_phi = np.array([views.phi[m][tracks[lead, m]] for m in trusted])
    lead_b = lead_q.mean()
    lead_a = np.exp(1j * np.angle(np.exp(1j * lead_phi).sum()))

    obj_xy, obj_ang, size, descriptors = views.features_seen(np.arange(m_count))
    local = (obj_xy - lead_b) / lead_a
    demo_poses = np.array([[*_as_xy(a * lead_b + b), wrap_angle(np.angle(a * lead_a))] for a, b in views.motion])
    model = ObjectModel(name=name, detector=features_list[0].detector, xy=np.stack([local.real, local.imag], axis=1),
                        ang=wrap_angle(obj_ang - np.angle(lead_a)), size=size, descriptors=descriptors,
                        demo_poses=demo_poses, height=height)
    return dataclasses.replace(model, demo_poses=_relocated(model, features_list, camera, config))


class _Views:
    """The demonstrations seen in object coordinates (demonstration 0's table frame before any
    correction) under one rigid motion each, and the candidate matches between them that land on the
    same place of the object: the workspace of one model build.

    z, th : M arrays, shape (N_m,): feature positions (complex, table metres) and orientations
    ref_members : array, shape (G,), complex   the group's frames in object coordinates
    member_tracks : array, shape (G, M), int
    """

    def __init__(self, features_list: list[Features], z: list, th: list, ref_members: np.ndarray,
                 member_tracks: np.ndarray, tol: Tolerance, config: VisionConfig) -> None:
        m_count = len(features_list)
        self.features_list, self.z, self.th = features_list, z, th
        self.ref_members, self.member_tracks, self.tol, self.config = ref_members, member_tracks, tol, config
        self.offsets = np.cumsum([0] + [len(f) for f in features_list])
        self.demo_of = np.repeat(np.arange(m_count), np.diff(self.offsets))
        self.motion: list = [None] * m_count
        self.q: list = [None] * m_count
        self.phi: list = [None] * m_count
        self.region: list = [None] * m_count
        self.edges: dict = {}

    def place(self, m: int, motion: tuple[complex, complex]) -> None:
        """Set demonstration m's motion (object -> table m) and its matches to the placed demonstrations."""
        self.motion[m] = motion
        self.q[m] = _inverse(*motion, self.z[m])
        self.phi[m] = wrap_angle(self.th[m] - np.angle(motion[0]))
        self.region[m] = _near(self.q[m], self.ref_members, self.config.object_radius_m)
        for n in range(len(self.motion)):
            if n != m and self.motion[n] is not None:
                pair = (min(m, n), max(m, n))
                self.edges[pair] = _consistent_matches(self.features_list, self.q, self.phi, self.region, *pair,
                                                       self.tol, self.config, self.offsets)

    def features_seen(self, demos: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Model features from the given demonstrations: those seen at one place of the object in enough
        of them (``support_fraction``).

        returns : xy (K,) complex and ang (K,) in object coordinates, size (K,), descriptors (K, L)
        """
        demos = np.asarray(demos)
        chosen = np.zeros(len(self.motion), dtype=bool)
        chosen[demos] = True
        edges = [e for (m, n), e in self.edges.items() if chosen[m] and chosen[n]]
        edges.append(self._track_edges(demos))
        edges = np.concatenate(edges, axis=1)
        total = self.offsets[-1]
        graph = coo_matrix((np.ones(edges.shape[1]), (edges[0], edges[1])), shape=(total, total))
        _, component = connected_components(graph, directed=False)
        in_region = np.concatenate(self.region) & chosen[self.demo_of]
        support = _support(component, self.demo_of, in_region)
        needed = max(2, math.ceil(self.config.support_fraction * len(demos))) if len(demos) > 1 else 1
        keep = in_region & (support[component] >= needed)

        all_q = np.concatenate(self.q)
        all_phi = np.concatenate(self.phi)
        all_size = np.concatenate([f.size for f in self.features_list])
        all_desc = np.concatenate([f.descriptors for f in self.features_list])
        xy, ang, size, descriptors = [], [], [], []
        for label in np.unique(component[keep]):
            idx = np.flatnonzero(keep & (component == label))
            medoid = idx[np.argmin(descriptor_distances(all_desc[idx], all_desc[idx]).sum(axis=1))]
            xy.append(all_q[idx].mean())
            ang.append(np.angle(np.exp(1j * all_phi[idx]).sum()))
            size.append(all_size[medoid])
            descriptors.append(all_desc[medoid])
        return (np.array(xy, dtype=complex), np.array(ang), np.array(size),
                np.array(descriptors, dtype=all_desc.dtype).reshape(len(xy), all_desc.shape[1]))

    def _track_edges(self, demos: np.ndarray) -> np.ndarray:
        """The group's own tracks as graph edges from the first chosen demonstration to the others, where
        the two ends lie at one place of the object (a hop to a twin does not).  returns : (2, E)."""
        first, rest = demos[0], demos[1:]
        if len(rest) == 0:
            return np.zeros((2, 0), dtype=int)
        start, ends = self.member_tracks[:, first], self.member_tracks[:, rest]          # (G,), (G, R)
        q_end = np.stack([self.q[m][self.member_tracks[:, m]] for m in rest], axis=1)  # (G, R)
        same = np.abs(q_end - self.q[first][start][:, None]) <= self.tol.distance
        src = np.broadcast_to(self.offsets[first] + start[:, None], ends.shape)[same]
        return np.stack([src, (self.offsets[rest][None, :] + ends)[same]])


def _consensus_motions(views: _Views, name: str, camera: Camera, config: VisionConfig,
                       height: float) -> np.ndarray:
    """Check each demonstration's motion against the model the other demonstrations give (section 3.7's
    multi-hypothesis fit at teach time); replace it where that fit is a distinct pose that clearly
    beats it.

    Tracks that hopped to the twin half of a nearly symmetric part give a motion turned by the
    symmetry; the features that tell the twins apart (seen where the other demonstrations put them)
    undo it.  Where the other demonstrations' model is ambiguous or absent in a demonstration, its
    tracked motion stays, and a warning names the demonstration.
    returns : array, shape (M,), bool -- the demonstrations whose motion was replaced
    """
    m_count = len(views.motion)
    changed = np.zeros(m_count, dtype=bool)
    if m_count < 3:
        return changed
    ambiguous: list[str] = []
    for m in range(m_count):
        xy, ang, size, descriptors = views.features_seen(np.delete(np.arange(m_count), m))
        if len(xy) < config.min_inliers:
            log.debug("%s: %d features seen in the demonstrations but %s, too few to check its tracked pose",
                      name, len(xy), views.features_list[m].source)
            continue
        others = ObjectModel(name=name, detector=views.features_list[m].detector, xy=np.stack([xy.real, xy.imag], 1),
                             ang=ang, size=size, descriptors=descriptors, demo_poses=np.zeros((0, 3)),
                             height=height)
        a, b = _refit(others, views.features_list[m], views.motion[m], camera, config, ambiguous)
        if not _same_pose(np.array([a]), np.array([b]), *views.motion[m], xy, views.tol)[0]:
            log.info("%s: the tracked pose in %s is replaced by the fit of the other demonstrations' model "
                     "(tracks on a symmetric twin?)", name, views.features_list[m].source)
            views.place(m, (a, b))
            changed[m] = True
    if ambiguous:
        log.warning("%s: the tracked pose is kept unchecked in %d of %d demonstrations, where the model of the "
                    "others fits a distinct pose nearly as well: %s", name, len(ambiguous), m_count,
                    "; ".join(ambiguous))
    return changed


def _relocated(model: ObjectModel, features_list: list[Features], camera: Camera, config: VisionConfig) -> np.ndarray:
    """The lead frame in each demonstration placed by the very fit that places it in a new scene
    (the consensus pose its rival: only a clearly better, distinct pose replaces it).

    Where the fit fails, the consensus pose stays (with a warning where it is ambiguous).
    returns : array, shape (M, 3)
    """
    ambiguous: list[str] = []
    poses = []
    for features, (x, y, ang) in zip(features_list, model.demo_poses):
        a, b = _refit(model, features, (np.exp(1j * ang), complex(x, y)), camera, config, ambiguous)
        poses.append([b.real, b.imag, np.angle(a)])
    if ambiguous:
        log.warning("%s: the model's own fit is ambiguous in %d of %d demonstrations, the consensus pose kept "
                    "there: %s", model.name, len(ambiguous), len(features_list), "; ".join(ambiguous))
    return np.array(poses).reshape(-1, 3)


def _refit(model: ObjectModel, features: Features, tracked: tuple[complex, complex], camera: Camera,
           config: VisionConfig, ambiguous: list[str]) -> tuple[complex, complex]:
    """The model's fit in a demonstration, or the tracked pose (a, b) where the fit fails (the reason
    appended to ``ambiguous`` when a distinct pose fits nearly as well)."""
    try:
        a, b, _ = _fit_pose(model, features, camera, config, tracked=tracked)
    except _AmbiguousFit as error:
        ambiguous.append(str(error))
        return tracked
    except FrameNotFoundError as error:
        log.debug("%s", error)
        return tracked
    return a, b


def build_object_models(features_list: list[Features], tracks: np.ndarray, labels: np.ndarray, leads: np.ndarray,
                        camera: Camera, config: VisionConfig) -> list[ObjectModel]:
    """One object model per group of redundant frames (section 3.4's groups and lead frames).

    Parameters
    ----------
    features_list, tracks, camera, config
        As in :func:`build_object_model`.
    labels : ndarray of int, shape (P,)
        The group of each track.
    leads : ndarray of int, shape (G,)
        The lead of each group.

    Returns
    -------
    list of ObjectModel
        G models, named "frame <lead>".
    """
    labels = np.asarray(labels)
    return [build_object_model(features_list, tracks, np.flatnonzero(labels == labels[lead]), int(lead), camera,
                               config) for lead in leads]


def fitted_lead_poses(models: list[ObjectModel]) -> tuple[np.ndarray, np.ndarray]:
    """The lead frames as the rigid fits of their whole objects place them in each demonstration.

    A lead keypoint's own orientation scatters by degrees between demonstrations; the fit over all
    of an object's features is consistent to a fraction of a degree, and it is where :func:`locate`
    puts the lead frame in a new scene.

    Parameters
    ----------
    models : list of ObjectModel
        G models of the same M demonstrations.

    Returns
    -------
    pos : ndarray, shape (M, G, 2)
        m.
    ang : ndarray, shape (M, G)
        rad.
    """
    poses = np.stack([model.demo_poses for model in models], axis=1)
    return poses[:, :, :2], poses[:, :, 2]


def locate(model: ObjectModel, features: Features, camera: Camera,
           config: VisionConfig) -> tuple[np.ndarray, float, int]:
    """Find the object in a new image and place its lead frame.

    Parameters
    ----------
    model : ObjectModel
        The object.
    features : Features
        The new image's, of the model's detector.
    camera : Camera
        The new image's camera model.
    config : VisionConfig
        The localisation settings (candidates, inliers, ambiguity).

    Returns
    -------
    pos : ndarray, shape (2,)
        m, base frame, on the plane of the object's features (``model.height`` above the table).
    ang : float
        rad on the table.
    n_inliers : int
        Model features in agreement with the pose.

    Raises
    ------
    FrameNotFoundError
        Naming the object and the image, if too few model features agree on one pose or a
        distinct pose explains nearly as many (ambiguous).
    InputError
        If the features come from another detector than the model's.
    """
    a, b, n_inliers = _fit_pose(model, features, camera, config)
    return _as_xy(b), float(np.angle(a)), n_inliers


class _AmbiguousFit(FrameNotFoundError):
    """A distinct pose fits nearly as well as the best (callers of :func:`locate` see a FrameNotFoundError)."""


def _fit_pose(model: ObjectModel, features: Features, camera: Camera, config: VisionConfig,
              tracked: tuple[complex, complex] | None = None) -> tuple[complex, complex, int]:
    """The rigid pose z -> a z + b of the model's coordinates on the table, as :func:`locate` finds it.

    tracked : a pose known otherwise (a demonstration's tracks, at teach time) or None; when given and
        distinct from the best fit, it is one more rival the best fit must beat clearly
    returns : a (|a| = 1), b, model features in agreement;  FrameNotFoundError as :func:`locate`
    """
    if features.detector != model.detector:
        raise InputError(f"{model.name}: the model holds {model.detector} descriptors, but {features.source} "
                         f"has {features.detector} features; detect with the model's detector")
    plane = camera.table_z + model.height
    tol = _table_tolerance(camera, features, config, plane)
    # Section 3.7: match the model's features in the new image, then fit the object's pose.
    k_idx, j_idx, distinctiveness = candidate_matches(model.descriptors, features.descriptors,
                                                      config.locate_candidates, config.locate_ratio)
    z_new = to_complex(camera.pixel_to_table(features.uv, plane))
    th_new = camera.angle_to_table(features.uv, features.angle, plane)
    matches = _Matches(k_idx, to_complex(model.xy)[k_idx], z_new[j_idx], wrap_angle(th_new[j_idx] - model.ang[k_idx]),
                       features.size[j_idx] / model.size[k_idx])
    poses = _pose_modes(matches, np.argsort(distinctiveness, kind="stable")[:config.max_hypotheses], tol)
    required = min(config.min_inliers, len(model))
    if not poses or poses[0][2] < required:
        best = poses[0][2] if poses else 0
        raise FrameNotFoundError(f"{model.name} not found in {features.source}: the best fit agrees with {best} "
                                 f"of {len(model)} model features, {required} needed")
    a_best, b_best, n_best = poses[0]
    extent = to_complex(model.xy)
    rivals = [n for a_r, b_r, n in poses[1:]
              if not _same_pose(np.array([a_r]), np.array([b_r]), a_best, b_best, extent, tol)[0]]
    if tracked is not None and not _same_pose(np.array([tracked[0]]), np.array([tracked[1]]), a_best, b_best,
                                              extent, tol)[0]:
        agree = inlier_matrix(np.array([tracked[0]]), np.array([tracked[1]]), matches.src, matches.dst,
                              matches.rotation, matches.scale, None, tol)
        rivals.append(int(count_inliers(agree, matches.k)[0]))
    rival = max(rivals, default=0)
    if rival >= required and n_best - rival < max(config.ambiguity_margin, config.ambiguity_fraction * n_best):
        raise _AmbiguousFit(f"{model.name} is ambiguous in {features.source}: two distinct poses fit "
                            f"{n_best} and {rival} model features (a symmetric part?)")
    return a_best, b_best, n_best


@dataclasses.dataclass(frozen=True)
class _Matches:
    """Candidate matches model feature -> new feature, sorted by model feature.

    k : (C,) int model feature; src : (C,) complex its lead-frame position; dst : (C,) complex the
    new feature's table position; rotation : (C,) orientation change; scale : (C,) size ratio
    """

    k: np.ndarray
    src: np.ndarray
    dst: np.ndarray
    rotation: np.ndarray
    scale: np.ndarray


def _pose_modes(matches: _Matches, hyp: np.ndarray, tol: Tolerance) -> list[tuple[complex, complex, int]]:
    """Distinct rigid poses the matches support, most supported first: [(a, b, model features)].

    One hypothesis per candidate in ``hyp`` (the most distinctive ones); the best is optimised
    locally, then the next best on the matches the poses before it leave unexplained (sequential
    RANSAC), so a symmetric part's twin pose is found as the runner-up. Each pose is scored on all
    the matches, so one fitted on the leftovers is then polished on all the matches it explains:
    scored unpolished, a refit of an earlier pose on one leftover match took that pose's inliers
    within the distance tolerance plus one at the edge of the angle tolerance, and outranked the
    precise fit (issue 9: pick_place seed 1 top-view scene 4, 0.6 deg and 1.2 mm off with 91
    inliers at 1.1 mm rms against 90 at 0.2 mm). Dropping such a refit instead would also drop a
    good pose found after a poor one (glue seed 0's book in a demonstration: 296 inliers after 3).
    """
    m = matches
    if len(hyp) == 0:
        return []
    a, b = point_hypotheses(m.src[hyp], m.dst[hyp], m.rotation[hyp], np.ones(len(hyp)))
    loose = inlier_matrix(a, b, m.src, m.dst, m.rotation, m.scale, m.src[hyp], tol)
    shapes = MatchShapes.of(m.rotation, m.scale)
    scores = count_inliers(loose, m.k)
    poses: list[tuple[complex, complex, int]] = []
    explained = np.zeros(len(m.src), dtype=bool)
    tried = np.zeros(len(hyp), dtype=bool)
    for _ in range(MODES_TRIED):
        h = int(np.argmax(np.where(tried, -1, scores)))
        if tried[h] or scores[h] < 1:
            break
        tried[h] = True
        if explained[hyp[h]]:
            continue
        free = np.flatnonzero(~explained)                 # fitted on the unexplained matches ...
        anchor = int(np.searchsorted(free, hyp[h]))
        a_h, b_h, _ = refine(anchor, loose[h, free], m.src[free], m.dst[free], m.rotation[free], m.scale[free],
                             True, tol)
        inliers = motion_inliers(a_h, b_h, m.src, m.dst, shapes, tol)
        if explained.any():                               # ... and fitted on all it is scored on
            a_h, b_h, inliers = polish(a_h, b_h, inliers, m.src, m.dst, m.rotation, m.scale, True, tol)
        poses.append((a_h, b_h, int(count_inliers(inliers[None], m.k)[0])))   # ... scored on all
        explained |= inliers
        scores = count_inliers(loose & ~explained, m.k)
    return sorted(poses, key=lambda p: -p[2])


def _table_tolerance(camera: Camera, features: Features, config: VisionConfig, plane: float) -> Tolerance:
    """The geometric tolerances in metres on the plane at height ``plane``, at the scale of the image."""
    metres_per_px = camera.metres_per_pixel(np.median(features.uv, axis=0), plane)
    return Tolerance(distance=config.geometric_threshold_px * metres_per_px,
                     angle=np.radians(config.angle_tolerance_deg), scale=config.scale_tolerance)


def _seed_motion(z, th, member_tracks: np.ndarray, lead_row: int, m: int,
                 tol: Tolerance) -> tuple[complex, complex, bool]:
    """Rigid motion demo 0 -> demo m of the group's tracked frames that move with the lead.

    member_tracks : array, shape (G, M), int;  lead_row : the lead's row in it
    returns : (a, b, single) -- ``single`` when no other tracked frame moves with the lead and the
        motion comes from the lead's own keypoint pose
    """
    src, dst = z[0][member_tracks[:, 0]], z[m][member_tracks[:, m]]
    rotation = wrap_angle(th[m][member_tracks[:, m]] - th[0][member_tracks[:, 0]])
    ones = np.ones(len(src))
    labels = motion_clusters(src, dst, rotation, ones, tol, min_size=2, rigid=True)
    with_lead = (labels == labels[lead_row]) & (labels[lead_row] >= 0)
    if with_lead.sum() >= 2:
        return (*fit_motion(src[with_lead], dst[with_lead], rigid=True), False)
    a, b = point_hypotheses(src[lead_row:lead_row + 1], dst[lead_row:lead_row + 1],
                            rotation[lead_row:lead_row + 1], np.ones(1))
    return complex(a[0]), complex(b[0]), True


def _refine_motion(seed: tuple[complex, complex, bool], features_list, z, th, region, lead_track: np.ndarray,
                   m: int, tol: Tolerance, config: VisionConfig) -> tuple[complex, complex]:
    """The seed motion demo 0 -> m refined on all matches between the object's neighbourhoods.

    A seed fitted to several tracked frames is trusted to the inlier tolerance; a seed from the lead
    frame alone (``single``) only to its keypoint orientation, so it is optimised by pairs first.
    """
    i0, im = (np.flatnonzero(r) for r in (region[0], region[m]))
    ia, ib = match_pair(features_list[0].subset(i0), features_list[m].subset(im), config)
    ia = np.r_[lead_track[0], i0[ia]]                      # the lead's own track is match 0
    ib = np.r_[lead_track[m], im[ib]]
    src, dst = z[0][ia], z[m][ib]
    rotation = wrap_angle(th[m][ib] - th[0][ia])
    scale = features_list[m].size[ib] / features_list[0].size[ia]
    a, b, single = seed
    start = inlier_matrix(np.array([a]), np.array([b]), src, dst, rotation, scale, src[:1] if single else None,
                          tol)[0]
    if single:
        a, b, inliers = refine(0, start, src, dst, rotation, scale, True, tol)
    else:
        a, b, inliers = polish(a, b, start, src, dst, rotation, scale, True, tol)
    return (a, b) if inliers.sum() >= 2 else seed[:2]


def _consistent_matches(features_list, q, phi, region, m: int, n: int, tol: Tolerance, config: VisionConfig,
                        offsets: np.ndarray) -> np.ndarray:
    """Candidate matches between demos m and n that land on the same place of the object
    (no ratio test: the position decides between a symmetric part's twins).

    returns : array, shape (2, E), int -- global feature indices (``offsets[m] + i``)
    """
    im, in_ = (np.flatnonzero(r) for r in (region[m], region[n]))
    ia, ib, _ = candidate_matches(features_list[m].descriptors[im], features_list[n].descriptors[in_],
                                  config.locate_candidates, config.locate_ratio)
    ia, ib = im[ia], in_[ib]
    same = (np.abs(q[m][ia] - q[n][ib]) <= tol.distance) & \
           (np.abs(wrap_angle(phi[m][ia] - phi[n][ib])) <= tol.angle)
    return np.stack([offsets[m] + ia[same], offsets[n] + ib[same]])


def _support(component: np.ndarray, demo_of: np.ndarray, in_region: np.ndarray) -> np.ndarray:
    """Number of distinct demonstrations in each connected component (region features only)."""
    pairs = np.unique(np.stack([component[in_region], demo_of[in_region]], axis=1), axis=0)
    return np.bincount(pairs[:, 0], minlength=component.max() + 1)


def _near(points: np.ndarray, anchors: np.ndarray, radius: float) -> np.ndarray:
    """Which points lie within ``radius`` of an anchor.  points (N,), anchors (G,) complex -> (N,) bool."""
    near = np.zeros(len(points), dtype=bool)
    for start in range(0, len(anchors), 256):
        near |= (np.abs(points[:, None] - anchors[None, start:start + 256]) <= radius).any(axis=1)
    return near


def _inverse(a: complex, b: complex, z: np.ndarray) -> np.ndarray:
    """Apply the inverse of the motion z -> a z + b."""
    return (z - b) / a


def _same_pose(a: np.ndarray, b: np.ndarray, a_ref: complex, b_ref: complex, extent: np.ndarray,
               tol: Tolerance) -> np.ndarray:
    """Which motions place every model feature near where (a_ref, b_ref) does.  returns (H,) bool."""
    worst = np.zeros(len(a))
    for start in range(0, len(extent), 256):
        chunk = extent[start:start + 256]
        gap = np.abs((a[:, None] - a_ref) * chunk[None, :] + (b[:, None] - b_ref))
        worst = np.maximum(worst, gap.max(axis=1))
    return worst <= DISTINCT_FACTOR * tol.distance


def _as_xy(z: complex) -> np.ndarray:
    return np.array([z.real, z.imag])
