"""Outline frames: candidate frames from the parts' outlines, for parts without texture.

At teach time (:func:`outline_frames`) the table's look is learnt from the demonstrations
(:mod:`tplfd.vision.table_look`), the regions that stand on it are described (area, length and
width from second moments, fill of the minimum-area rectangle, skew along the long axis, colour at
the table's light) and matched across the demonstrations by size and colour (an assignment per
demonstration). The regions are the matte ones and the textured ones that keypoints matched in every
demonstration do not carry (fewer than CARRIED of them inside: a small metal part whose repeating
thread the keypoint matching cannot follow, such as the bolt). A region's symmetry sets its frame's
orientation: a disc has none (an orientation-less frame, a ring Gaussian in the TP-GMM), a square is
the same under 90 deg (the minimum-area rectangle's angle modulo 90 deg), a rectangle under 180 deg
(the long axis), an outline with a heavier end under none (the long axis towards the skew; a part
whose skew is small in each image but clear in the median over the demonstrations, a bolt's head,
counts as heavier-ended). Under a symmetry the angle taken is
the one nearest the demonstrations' mean. The pose is then aligned sub-pixel to the part's edge
(:mod:`tplfd.vision.edge_fit`) with the outline of the first demonstration as the template, whose
frame is the frame of the part.

In a new scene (:func:`locate_outline`) the regions of the image are described the same way; the
one that matches the part's size and colour is taken, unless another matches about as well
(ambiguous: an error naming both places) or none does: then a larger region of its colour may hold it
touching another part of that colour (:mod:`tplfd.vision.separate`), else an error names the
nearest region and why it differs. The edge fit must see most of the outline, in every direction (a
part partly covered, or touching another so that it cannot be told apart, is reported, never
silently mislocated).
"""

from __future__ import annotations

import base64
import dataclasses
import math

import cv2
import numpy as np
from scipy.optimize import linear_sum_assignment

from tplfd.errors import FrameNotFoundError, InputError
from tplfd.vision.camera import Camera
from tplfd.vision.edge_fit import SEARCH_PX, SEEN_PX, EdgeFit, fit_outline, outline_normals, wall_offsets
from tplfd.vision.heights import poses_at_height
from tplfd.vision.separate import AMBIGUOUS, MIN_ON_BOUNDARY, places_in_region
from tplfd.vision.table_look import LitImage, fit_light, learn_table, regions

COARSE = 4                 # the regions are found at 1/COARSE of the image's resolution
MATTE_SPREAD = 12.0        # grey-level deviation under which a region is matte (a plain part)
MATCH_COST = 3.0           # a region matches a part below this cost (:func:`match_cost`)
CARRIED = 3                # a textured region with this many keypoints matched in every demonstration has keypoint frames
HEAVY_END = 0.08           # median |skew| over the demonstrations beyond which an elongated outline has a heavier end
AMBIGUOUS_MARGIN = 1.0     # a second region this close to the best cost makes a fit ambiguous
MIN_SEEN = 0.6             # the edge fit must find the edge along this fraction of the outline,
MIN_SEEN_TEXTURED = 0.5    # of a textured part's (its edge on the chromaticity, fainter where walls stand)
MIN_ACROSS = 0.1           # ... and in every direction: EdgeFit.across (a fit slid along its part's sides
                           # still sees them, but not the ends that would stop it)
MIN_AREA_M2 = 2.5e-4       # smallest region considered, m^2 (a 16 mm square)
OUTLINE_POINTS = 240
TEMPLATE_ROUNDS = 2        # times the template outline is moved to the demonstrations' edges
WALL_STEP = 0.005          # m: a textured part's walls are tried at heights this far apart (:func:`_wall_height`) ...
WALL_RISE = 1.25           # ... until the demonstrations' disagreement with one outline rises this many times its least
MAX_WALLS = 0.1            # m, or reaches this height (the tallest wall tplfd.vision.faces drops)
END_SHIFTS = 4             # a fit from a region also starts 1 to this many search widths along its axis each way,
ELONGATED = 2.0            # if the outline is this many times longer than wide
ENDS_TOLD = 0.05           # an outline tells its ends apart if its half turn leaves this fraction of it beyond SEEN_PX


@dataclasses.dataclass(frozen=True)
class Shape:
    """One region described on the table.

    centre : (2,) metres;  angle : radians, the frame's orientation under ``period`` (raw: not yet
    brought near a reference);  area : m^2;  length, width : sqrt(12 x second moments) along the
    long and short axes, metres;  fill : area / minimum-area rectangle;  skew : third moment along
    the long axis / sigma^3;  rect_angle : the minimum-area rectangle's angle;  colour : (3,) BGR at
    the table's light;  region : the pixels;  pixel : the size of one of its pixels on the table, metres
    """

    centre: np.ndarray
    axis_angle: float
    area: float
    length: float
    width: float
    fill: float
    skew: float
    rect_angle: float
    colour: np.ndarray
    matte: bool
    touches_border: bool
    region: object
    pixel: float = 0.0

    @property
    def period(self) -> float:
        """The outline's symmetry: 0 a disc (no orientation), pi/2 a square, pi a rectangle, 2 pi none."""
        return symmetry_period(self.length / self.width, self.fill, self.skew)

    def angle(self, period: float) -> float:
        """The frame's orientation under ``period`` (any representative)."""
        if period == 0:
            return 0.0
        if period < math.pi:
            return self.rect_angle
        if period > math.pi and self.skew < 0:
            return self.axis_angle + math.pi
        return self.axis_angle


def symmetry_period(aspect: float, fill: float, skew: float) -> float:
    """0 (disc), pi/2 (square), pi (rectangle, mirror), 2 pi (none) from a region's moments."""
    if aspect < 1.15:
        return 0.0 if fill < 0.86 else math.pi / 2
    return 2 * math.pi if abs(skew) > 0.2 else math.pi


def nearest_angle(angle: float, period: float, reference: float) -> float:
    """The angle equal to ``angle`` under ``period`` that is nearest ``reference`` (0 for a disc)."""
    if period == 0:
        return 0.0
    return reference + (angle - reference + period / 2) % period - period / 2


def describe(region, camera: Camera, scale: float = 1.0) -> Shape:
    """The :class:`Shape` of a region whose pixels are at ``scale`` times the camera's pixels."""
    uv = region.pixels() * scale + 0.5 * (scale - 1)
    xy = camera.pixel_to_table(uv)
    centre = xy.mean(axis=0)
    metres_px = camera.metres_per_pixel(uv.mean(axis=0)) * scale
    area = len(xy) * metres_px ** 2
    d = xy - centre
    values, vectors = np.linalg.eigh(d.T @ d / len(d))
    major = vectors[:, 1]
    along = d @ major
    sigma = math.sqrt(max(values[1], 1e-12))
    (_, _), (w, h), _ = cv2.minAreaRect(xy.astype(np.float32))
    rect = cv2.boxPoints(cv2.minAreaRect(xy.astype(np.float32)))
    edge = rect[1] - rect[0]
    rect_area = max((w + metres_px) * (h + metres_px), 1e-12)
    return Shape(centre=centre, axis_angle=math.atan2(major[1], major[0]), area=area,
                 length=math.sqrt(12 * max(values[1], 0)), width=math.sqrt(12 * max(values[0], 1e-12)),
                 fill=area / rect_area, skew=float(np.mean(along ** 3)) / sigma ** 3,
                 rect_angle=math.atan2(edge[1], edge[0]), colour=np.asarray(region.colour, float),
                 matte=region.colour_spread <= MATTE_SPREAD, touches_border=region.touches_border, region=region,
                 pixel=metres_px)


def match_cost(shape: Shape, area: float, length: float, width: float, colour: np.ndarray) -> float:
    """How unlike a part (area, length, width, colour) a region is: ~1 per 15 % of size or 25 grey levels.

    A size is measured to about one pixel of the region's resolution (``shape.pixel``, metres), so a
    difference of one such pixel counts as 15 % at most: a bolt 15 mm wide is 4-5 coarse pixels across.
    """
    def unlike(a: float, b: float, pixel: float) -> float:
        return abs(math.log(a / b)) / (0.15 + pixel / max(a, b))

    pixel = shape.pixel
    return (unlike(shape.area, area, pixel * (shape.length + shape.width)) + unlike(shape.length, length, pixel)
            + unlike(shape.width, width, pixel) + float(np.linalg.norm(shape.colour - colour)) / 25.0)


@dataclasses.dataclass(frozen=True)
class Scene:
    """One image seen for outlines: at the table's light, and its regions' shapes."""

    lit: LitImage
    shapes: list[Shape]


def see(image: np.ndarray, table_coarse: np.ndarray, camera: Camera) -> Scene:
    """The regions of ``image`` (H, W, 3) uint8 against the table look at 1/COARSE resolution."""
    image = np.asarray(image)
    H, W = image.shape[:2]
    if image.ndim != 3 or image.shape[2] != 3 or table_coarse.shape != (math.ceil(H / COARSE),
                                                                        math.ceil(W / COARSE), 3):
        raise InputError(f"image {image.shape} does not match the table look {table_coarse.shape} "
                         f"(1/{COARSE} of the image the model was taught with)")
    small = _shrink(image)
    light = fit_light(small, table_coarse)
    v, u = np.mgrid[0:small.shape[0], 0:small.shape[1]]
    found = regions(small, table_coarse, min_area_px=int(MIN_AREA_M2 / (camera.metres_per_pixel() * COARSE) ** 2),
                    gain=light.gain(u, v), down=_down(camera) if camera.perspective else None)
    shapes = [describe(r, camera, COARSE) for r in found]
    return Scene(LitImage(image, light.at_scale(COARSE)), shapes)


def _down(camera: Camera):
    """(2,) coarse pixel -> (2,) the displacement, coarse pixels, from a point 5 cm above the table seen
    there to its foot on the table (a side wall lies that way from its top face)."""
    def down(uv: np.ndarray) -> np.ndarray:
        full = np.asarray(uv, float).reshape(1, 2) * COARSE + 0.5 * (COARSE - 1)
        foot = camera.table_to_pixel(camera.pixel_to_table(full, camera.table_z + 0.05))
        return (foot - full)[0] / COARSE
    return down


def _shrink(image: np.ndarray) -> np.ndarray:
    H, W = image.shape[:2]
    return cv2.resize(image, (math.ceil(W / COARSE), math.ceil(H / COARSE)), interpolation=cv2.INTER_AREA)


@dataclasses.dataclass(frozen=True)
class OutlineModel:
    """What is needed to find a part by its outline in a new scene.

    name : how messages name it;  colour : (3,) BGR at the table's light;  area (m^2), length,
    width (m): its size on the table plane;  period : its symmetry (0, pi/2, pi, 2 pi);  reference :
    the mean orientation of the demonstrations (angles are taken nearest it);  outline : (N, 2) in
    its frame, metres, on the table plane;  demo_poses : (M, 3) its pose in each demonstration on the
    plane of its top face;  table : (h, w, 3) uint8, the table's look at 1/COARSE resolution;
    height : of its top face above the table, metres (:meth:`lifted`);  textured : a textured part
    (not matte), whose edge is fitted on the chromaticity (:func:`tplfd.vision.edge_fit.fit_outline`);
    walls : for a textured part, the height (m) of the side walls its edges show through a pinhole
    (beyond the outline where they face the camera: :func:`tplfd.vision.edge_fit.wall_offsets`)

    The outline is fitted where the camera's rays meet the table plane: through a pinhole the top
    face, ``height`` above the table, is seen there magnified about the camera's nadir by
    H / (H - height), the same in every image (a central projection between parallel planes is a
    homothety), so one rigid outline fits it everywhere; the frame is then moved along its pixel's ray
    to the top face (:func:`tplfd.vision.heights.poses_at_height`).
    """

    name: str
    colour: np.ndarray
    area: float
    length: float
    width: float
    period: float
    reference: float
    outline: np.ndarray
    demo_poses: np.ndarray
    table: np.ndarray
    height: float = 0.0
    textured: bool = False
    walls: float = 0.0

    @property
    def oriented(self) -> bool:
        return self.period != 0

    def __len__(self) -> int:
        return len(self.outline)

    def cost(self, shape: Shape) -> float:
        return match_cost(shape, self.area, self.length, self.width, self.colour)

    def lifted(self, camera: Camera, height: float) -> "OutlineModel":
        """This model, fitted on the table plane, with its frame on the plane ``height`` above it."""
        if self.height != 0.0:
            raise InputError(f"{self.name} is already on the plane {self.height * 1e3:.1f} mm above the table")
        poses = poses_at_height(camera, self.demo_poses, height)
        if not self.oriented:
            poses[:, 2] = 0.0
        return dataclasses.replace(self, demo_poses=poses, height=float(height))

    def to_dict(self) -> dict:
        """Plain JSON types; the table look as a base64 PNG."""
        ok, png = cv2.imencode(".png", self.table)
        return {"name": self.name, "colour": self.colour.tolist(), "area": self.area, "length": self.length,
                "width": self.width, "period": self.period, "reference": self.reference,
                "outline": self.outline.tolist(), "demo_poses": self.demo_poses.tolist(), "height": self.height,
                "textured": self.textured, "walls": self.walls,
                "table_png": base64.b64encode(png.tobytes()).decode("ascii")}

    @classmethod
    def from_dict(cls, data: dict, source: str = "outline model") -> "OutlineModel":
        """Inverse of :meth:`to_dict`; malformed data is an InputError naming ``source``."""
        keys = ("name", "colour", "area", "length", "width", "period", "reference", "outline", "demo_poses",
                "table_png")
        missing = [k for k in keys if not isinstance(data, dict) or k not in data]
        if missing:
            raise InputError(f"{source}: outline model lacks {missing}")
        try:
            table = cv2.imdecode(np.frombuffer(base64.b64decode(data["table_png"]), np.uint8), cv2.IMREAD_COLOR)
            model = cls(str(data["name"]), np.asarray(data["colour"], float).reshape(3), float(data["area"]),
                        float(data["length"]), float(data["width"]), float(data["period"]),
                        float(data["reference"]), np.asarray(data["outline"], float).reshape(-1, 2),
                        np.asarray(data["demo_poses"], float).reshape(-1, 3), table,
                        float(data.get("height", 0.0)), bool(data.get("textured", False)),
                        float(data.get("walls", 0.0)))
        except (TypeError, ValueError, cv2.error) as error:
            raise InputError(f"{source}: outline model is malformed: {error}") from None
        if table is None or len(model.outline) < 8 or min(model.area, model.length, model.width) <= 0:
            raise InputError(f"{source}: outline model needs a table image, >= 8 outline points and a size")
        return model


@dataclasses.dataclass(frozen=True)
class OutlineFrames:
    """P outline frames in M demonstrations: pos (M, P, 2), ang (M, P), oriented (P,), models (P)."""

    pos: np.ndarray
    ang: np.ndarray
    oriented: np.ndarray
    models: list[OutlineModel]

    def __len__(self) -> int:
        return len(self.models)


def outline_frames(images, camera: Camera, carried=None) -> OutlineFrames:
    """Outline frames of the parts that move across the demonstration images (M, H, W, 3): the matte
    ones, and the textured ones that keypoints do not carry.

    carried : per image, array (K, 2) of the pixels of the keypoints matched in every demonstration
        (None: none; a textured region then gets an outline frame too)
    """
    images = [np.asarray(im) for im in images]
    table = np.clip(_shrink(learn_table(images)), 0, 255).astype(np.uint8)
    scenes = [see(im, table, camera) for im in images]
    carried = [np.zeros((0, 2))] * len(images) if carried is None else carried
    shapes = [[s for s in sc.shapes if not s.touches_border and (s.matte or _inside(s.region, uv) < CARRIED)]
              for sc, uv in zip(scenes, carried)]
    tracks = _match_across(shapes)
    models, pos, ang = [], [], []
    for p, track in enumerate(tracks):
        seen = [shapes[m][k] for m, k in enumerate(track)]
        model = _model(f"outline {p}", seen, scenes, table, camera)
        if model is None:
            continue
        models.append(model)
        pos.append(model.demo_poses[:, :2])
        ang.append(model.demo_poses[:, 2])
    m_count = len(images)
    return OutlineFrames(pos=np.stack(pos, axis=1) if pos else np.zeros((m_count, 0, 2)),
                         ang=np.stack(ang, axis=1) if ang else np.zeros((m_count, 0)),
                         oriented=np.array([m.oriented for m in models], dtype=bool), models=models)


def _inside(region, uv: np.ndarray) -> int:
    """How many of the full-resolution pixels ``uv`` (K, 2) lie in a region found at 1/COARSE."""
    cell = np.floor((np.asarray(uv, float).reshape(-1, 2) + 0.5) / COARSE).astype(int) - region.box
    h, w = region.mask.shape
    ok = (cell[:, 0] >= 0) & (cell[:, 1] >= 0) & (cell[:, 0] < w) & (cell[:, 1] < h)
    return int(region.mask[cell[ok, 1], cell[ok, 0]].sum())


def _match_across(shapes: list[list[Shape]]) -> list[list[int]]:
    """Regions matched across all demonstrations, by size and colour: one index per demonstration."""
    reference = shapes[0]
    if not reference:
        return []
    assigned = np.full((len(reference), len(shapes)), -1)
    assigned[:, 0] = np.arange(len(reference))
    for m in range(1, len(shapes)):
        if not shapes[m]:
            return []
        cost = np.array([[match_cost(b, a.area, a.length, a.width, a.colour) for b in shapes[m]] for a in reference])
        rows, cols = linear_sum_assignment(cost)
        good = cost[rows, cols] < MATCH_COST
        assigned[rows[good], m] = cols[good]
    return [list(row) for row in assigned if (row >= 0).all()]


def _model(name: str, seen: list[Shape], scenes: list[Scene], table: np.ndarray, camera: Camera) -> OutlineModel | None:
    """The outline model of one matched region; None when it does not move (part of the table)."""
    centres = np.array([s.centre for s in seen])
    if np.linalg.norm(centres - centres.mean(axis=0), axis=1).max() < 0.005:
        return None
    textured = sum(not s.matte for s in seen) > len(seen) / 2      # its edge by chromaticity (edge_fit)
    periods = [s.period for s in seen]
    period = max(set(periods), key=periods.count)
    if period == math.pi and np.median([abs(s.skew) for s in seen]) > HEAVY_END:
        period = 2 * math.pi                       # a heavier end, faint in each image (a bolt's head)
    raw = np.array([s.angle(period) for s in seen])
    reference = _mean_angle(raw, period)
    poses = np.column_stack([centres, [nearest_angle(a, period, reference) for a in raw]])
    outline = _template(seen[0], poses[0], camera, period)
    walls = 0.0
    if textured and camera.perspective:        # its walls, of its hue, seen beyond its outline (edge_fit)
        walls = _wall_height(scenes, seen, outline, poses, camera, period != 0)
        outline = _without_walls(outline, poses[0], camera, walls)
    for round_ in range(TEMPLATE_ROUNDS):     # the outline moved to the edges the demonstrations show
        fit = _fit_from_region if round_ == 0 else fit_outline
        fitted = [fit(sc.lit, s.colour, outline, pose, camera, period != 0, measure_px=1.5 * COARSE,
                      chroma=textured, walls=walls)
                  for sc, s, pose in zip(scenes, seen, poses)]
        outline = _moved(outline, fitted, period == 0)
        poses = np.array([f.pose for f in fitted])
    fitted = [fit_outline(sc.lit, s.colour, outline, pose, camera, period != 0, chroma=textured, walls=walls)
              for sc, s, pose in zip(scenes, seen, poses)]
    if period > math.pi and _ends_told(outline, camera):     # a demonstration a half turn off: the moved
        fitted = [_either_way(f, sc.lit, s.colour, outline, camera, chroma=textured, walls=walls)
                  for f, sc, s in zip(fitted, scenes, seen)]
    poses = np.array([f.pose for f in fitted])
    poses[:, 2] = [nearest_angle(a, period, reference) for a in poses[:, 2]]
    colour = np.median([s.colour for s in seen], axis=0)
    return OutlineModel(name=name, colour=colour, area=float(np.median([s.area for s in seen])),
                        length=float(np.median([s.length for s in seen])),
                        width=float(np.median([s.width for s in seen])), period=period, reference=reference,
                        outline=outline, demo_poses=poses, table=table, textured=textured, walls=walls)


def _moved(outline: np.ndarray, fitted: list[EdgeFit], disc: bool = False) -> np.ndarray:
    """The outline (N, 2) moved along its normals to the median edge its fits (M) found, where at least
    half of them (and 2) found one; a disc stays a circle about its frame's origin, its axis: only its
    radius moves (by the median of all)."""
    offsets, found = _found_offsets(fitted)
    shift = np.zeros(len(outline))
    if disc:
        shift[:] = np.nanmedian(offsets) if np.isfinite(offsets).any() else 0.0
    else:
        shift[found] = np.nanmedian(offsets[:, found], axis=0)
    return outline + shift[:, None] * outline_normals(outline)


def _found_offsets(fitted: list[EdgeFit]) -> tuple[np.ndarray, np.ndarray]:
    """The fits' (M) offsets (M, N) and which outline points (N,) at least half of them (and 2) found."""
    offsets = np.array([f.offsets for f in fitted])
    return offsets, np.isfinite(offsets).sum(axis=0) >= max(2, len(fitted) // 2)


def _without_walls(outline: np.ndarray, pose: np.ndarray, camera: Camera, walls: float) -> np.ndarray:
    """A region's outline (N, 2) at ``pose`` with the walls ``walls`` m tall that it took in removed."""
    return outline - wall_offsets(outline, pose, camera, walls)[:, None] * outline_normals(outline)


def _wall_height(scenes: list[Scene], seen: list[Shape], outline: np.ndarray, poses: np.ndarray, camera: Camera,
                 oriented: bool) -> float:
    """The height (m) of a textured part's side walls, of its hue, as its edges in the demonstrations
    show them: at every WALL_STEP from 0, the template (N, 2) without those walls is moved once to
    the edges the demonstrations (M, from their regions' poses (M, 3)) show and refitted; a wrong
    height leaves each demonstration's edge off the one rigid outline by what its place in the image
    shows of the walls, so the height is where the demonstrations disagree least
    (:func:`_disagreement`): the low of a parabola through the least and its neighbours. The scan
    stops once the disagreement is WALL_RISE x its least (or at MAX_WALLS)."""
    heights, scores = [], []
    while not scores or (scores[-1] < WALL_RISE * min(scores) and heights[-1] < MAX_WALLS):
        height = len(heights) * WALL_STEP
        top = _without_walls(outline, poses[0], camera, height)
        fitted = [fit_outline(sc.lit, s.colour, top, pose, camera, oriented, measure_px=1.5 * COARSE, chroma=True,
                              walls=height) for sc, s, pose in zip(scenes, seen, poses)]
        top = _moved(top, fitted, not oriented)
        scores.append(_disagreement([fit_outline(sc.lit, s.colour, top, f.pose, camera, oriented, chroma=True,
                                                 walls=height) for sc, s, f in zip(scenes, seen, fitted)]))
        heights.append(height)
    k = int(np.argmin(scores))
    if 0 < k < len(scores) - 1:
        curve = scores[k - 1] - 2 * scores[k] + scores[k + 1]
        if curve > 0:
            return heights[k] + WALL_STEP * float(np.clip(0.5 * (scores[k - 1] - scores[k + 1]) / curve, -0.5, 0.5))
    return heights[k]


def _disagreement(fitted: list[EdgeFit]) -> float:
    """How far the edges its fits (M) found lie from one rigid outline: the median over the outline
    points that at least half of them (and 2) found of each fit's offset from their median, metres."""
    offsets, found = _found_offsets(fitted)
    if not found.any():
        return np.inf
    kept = offsets[:, found]
    return float(np.nanmedian(np.abs(kept - np.nanmedian(kept, axis=0))))


def _mean_angle(angles: np.ndarray, period: float) -> float:
    """Circular mean of angles defined modulo ``period`` (0: none)."""
    if period == 0:
        return 0.0
    k = 2 * math.pi / period
    return float(np.angle(np.exp(1j * k * angles).sum()) / k)


def _template(shape: Shape, pose: np.ndarray, camera: Camera, period: float) -> np.ndarray:
    """The outline (N, 2) in the part's frame: a circle for a disc, else the region's contour."""
    if period == 0:
        radius = math.sqrt(shape.area / math.pi)
        t = np.linspace(0, 2 * math.pi, OUTLINE_POINTS, endpoint=False)
        return radius * np.column_stack([np.cos(t), np.sin(t)])
    region = shape.region
    mask = np.pad(region.mask.astype(np.uint8), 1)
    contours, _ = cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    contour = max(contours, key=len)[:, 0, :].astype(float) - 1 + region.box
    uv = contour * COARSE + 0.5 * (COARSE - 1)
    xy = _resample(camera.pixel_to_table(uv), OUTLINE_POINTS)
    xy += 0.5 * COARSE * camera.metres_per_pixel() * outline_normals(xy)     # pixel centres -> the edge
    c, s = math.cos(pose[2]), math.sin(pose[2])
    return (xy - pose[:2]) @ np.array([[c, -s], [s, c]])


def _resample(points: np.ndarray, n: int) -> np.ndarray:
    """A closed polygon resampled to ``n`` points evenly along its length."""
    closed = np.vstack([points, points[:1]])
    length = np.r_[0, np.cumsum(np.linalg.norm(np.diff(closed, axis=0), axis=1))]
    at = np.linspace(0, length[-1], n, endpoint=False)
    return np.column_stack([np.interp(at, length, closed[:, k]) for k in range(2)])


def locate_outline(model: OutlineModel, scene: Scene, camera: Camera) -> tuple[np.ndarray, float, int]:
    """The part's frame in a new scene by its outline (section 3.7 for a part without features).

    returns : position (2,) metres, on the plane of the part's top face, orientation (radians; 0 for
        a disc), outline points that found the edge.  Raises FrameNotFoundError naming the part when no region matches its size and
        colour, when two do about equally, or when its edge is seen along too little of its outline.
    """
    size = f"{model.length * 1e3:.0f} x {model.width * 1e3:.0f} mm"
    if not scene.shapes:
        raise FrameNotFoundError(f"{model.name} not found: nothing stands on the table")
    costs = np.array([model.cost(s) for s in scene.shapes])
    order = np.argsort(costs)
    best = scene.shapes[order[0]]
    if costs[order[0]] >= MATCH_COST:
        inside = _inside_larger(model, scene, camera)
        if inside is None:
            ratio = best.area / model.area
            why = ("touching another part, or a second part on it? its outline fits no larger region of its "
                   "colour" if ratio > 1.2 else "partly covered?" if ratio < 0.8 else "another colour")
            raise FrameNotFoundError(f"{model.name} not found: no region of its size ({size}) and colour; the "
                                     f"nearest, at {_at(best.centre, model, camera)} m, has {ratio:.2f}x its "
                                     f"area and colour {np.round(best.colour).astype(int).tolist()} vs "
                                     f"{np.round(model.colour).astype(int).tolist()} ({why})")
        best, start = inside
    else:
        if len(order) > 1 and costs[order[1]] < costs[order[0]] + AMBIGUOUS_MARGIN:
            other = scene.shapes[order[1]]
            raise FrameNotFoundError(f"{model.name} is ambiguous: two regions match its size ({size}) and colour, "
                                     f"at {_at(best.centre, model, camera)} and {_at(other.centre, model, camera)} m")
        start = np.r_[best.centre, nearest_angle(best.angle(model.period), model.period, model.reference)]
    fit = _fit_from_region(scene.lit, best.colour, model.outline, start, camera, model.oriented,
                           chroma=model.textured, walls=model.walls)
    if model.period > math.pi and _ends_told(model.outline, camera):
        fit = _either_way(fit, scene.lit, best.colour, model.outline, camera, chroma=model.textured, walls=model.walls)
    if not _holds(fit, model.textured):
        raise FrameNotFoundError(f"{model.name} not found: its edge is seen along {fit.seen:.0%} of its outline "
                                 f"({fit.across:.0%} across its least seen direction) "
                                 f"at {_at(fit.pose[:2], model, camera)} m (partly covered, or touching "
                                 f"another part?)")
    pose = poses_at_height(camera, fit.pose, model.height)[0]
    angle = nearest_angle(pose[2], model.period, model.reference)
    return pose[:2], float(angle), int(round(fit.seen * len(model)))


def _fit_from_region(lit, colour, outline: np.ndarray, pose: np.ndarray, camera: Camera, oriented: bool,
                     **options) -> EdgeFit:
    """:func:`fit_outline` started at a region's pose and, for an elongated outline, also at poses
    shifted along its long axis by 1 to END_SHIFTS times SEARCH_PX[0] pixels each way: a region that
    lost an end of its part (a bolt's pale tip against a pale table), or holds a wall at one end and
    none at the other as its place shows them through a pinhole, has its centre off along that axis by
    more than a fit reaches (its ends must be found within the search, and a step per width reaches
    about 3 px: a plain bolt's regions 3.6-4.4 px off were refused, ends unseen, when the starts were
    twice the search apart). A shifted fit is taken only if it both sees more of the edge and holds
    its position better (:attr:`EdgeFit.held`; of those, the best held): a fit slid along the axis
    sees the long sides as well, and the first template at teach sees the ends poorly anywhere. A fit
    that a new scene would take (:func:`_holds`) is not searched further."""
    fit = fit_outline(lit, colour, outline, pose, camera, oriented, **options)
    d = outline - outline.mean(axis=0)
    values, vectors = np.linalg.eigh(d.T @ d)
    if values[1] < ELONGATED ** 2 * values[0] or _holds(fit, options.get("chroma", False)):
        return fit
    c, s = math.cos(pose[2]), math.sin(pose[2])
    step = SEARCH_PX[0] * camera.metres_per_pixel() * np.array([[c, -s], [s, c]]) @ vectors[:, 1]
    shifted = [fit_outline(lit, colour, outline, np.r_[pose[:2] + k * step, pose[2]], camera, oriented, **options)
               for k in range(-END_SHIFTS, END_SHIFTS + 1) if k]
    better = [f for f in shifted if f.seen > fit.seen and f.held > fit.held]
    return max(better, key=lambda f: f.held) if better else fit


def _holds(fit: EdgeFit, textured: bool) -> bool:
    """Whether a fit found its part's edge along enough of its outline (MIN_SEEN, MIN_SEEN_TEXTURED
    for a part whose edge is fitted on the chromaticity) and in every direction (MIN_ACROSS)."""
    return fit.seen >= (MIN_SEEN_TEXTURED if textured else MIN_SEEN) and fit.across >= MIN_ACROSS


def _either_way(fit: EdgeFit, lit, colour, outline: np.ndarray, camera: Camera, **options) -> EdgeFit:
    """A fit of an outline with a heavier end (N, 2), or the fit from its half turn about the outline's
    centroid if that sees more of the edge and holds its position better: the end told from a region's
    skew is faint (a plain bolt's walls change its region's skew through a pinhole: 0.007 in one of
    seed 1's demonstrations, whose frame was then a half turn off)."""
    c, s = math.cos(fit.pose[2]), math.sin(fit.pose[2])
    centre = fit.pose[:2] + 2 * np.array([[c, -s], [s, c]]) @ _area_centroid(outline)
    turned = fit_outline(lit, colour, outline, np.r_[centre, fit.pose[2] + math.pi], camera, True, **options)
    return turned if turned.seen > fit.seen and turned.held > fit.held else fit


def _ends_told(outline: np.ndarray, camera: Camera) -> bool:
    """Whether an outline (N, 2) differs from its half turn about its centroid where an edge fit sees
    it: at least ENDS_TOLD of the turned points lie farther than SEEN_PX from the outline. A box whose
    region is heavier at one end only by the walls it holds through a pinhole has a moved outline
    within 1.1 px of its half turn all round (sort_boards seed 3, textured: the half turn "won" by
    one point of 240 in 2 of 5 demonstrations, its frame on no part); a bolt's head leaves 12-45 %
    of it beyond."""
    turned = 2 * _area_centroid(outline) - outline
    contour = outline.astype(np.float32).reshape(-1, 1, 2)
    off = np.array([abs(cv2.pointPolygonTest(contour, (float(x), float(y)), True)) for x, y in turned])
    return bool(np.mean(off > SEEN_PX * camera.metres_per_pixel()) >= ENDS_TOLD)


def _area_centroid(points: np.ndarray) -> np.ndarray:
    """The centroid (2,) of the area a closed polygon (N, 2) encloses."""
    x, y = points.T
    cross = x * np.roll(y, -1) - np.roll(x, -1) * y
    return np.array([np.sum((x + np.roll(x, -1)) * cross), np.sum((y + np.roll(y, -1)) * cross)]) / (3 * np.sum(cross))


def _inside_larger(model: OutlineModel, scene: Scene, camera: Camera) -> tuple[Shape, np.ndarray] | None:
    """The part inside a larger region of its colour (it touches another part of that colour,
    :mod:`tplfd.vision.separate`): that region and the starting pose (3,) on the table plane, or None
    when its outline fits inside no such region. FrameNotFoundError when two places fit about equally."""
    metres_px = camera.metres_per_pixel() * COARSE
    for shape in scene.shapes:
        if shape.area < 1.2 * model.area or np.linalg.norm(shape.colour - model.colour) >= 25.0:
            continue
        step = 0.01 * np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]) + shape.centre       # the camera near it
        uv = camera.table_to_pixel(step) / COARSE
        to_pixels = np.column_stack([uv[1] - uv[0], uv[2] - uv[0]]) / 0.01
        places = places_in_region(shape.region.mask, model.outline, to_pixels, model.period,
                                  0.5 * model.width / metres_px)
        if not places or places[0].on_boundary < MIN_ON_BOUNDARY:
            continue
        at = [camera.pixel_to_table(((p.uv + shape.region.box) * COARSE + 0.5 * (COARSE - 1))[None])[0] for p in places]
        if len(places) > 1 and places[1].on_boundary > places[0].on_boundary - AMBIGUOUS:
            raise FrameNotFoundError(f"{model.name} is ambiguous: it touches a part of its colour and its outline "
                                     f"fits that region at {_at(at[0], model, camera)} and "
                                     f"{_at(at[1], model, camera)} m alike")
        return shape, np.r_[at[0], nearest_angle(places[0].angle, model.period, model.reference)]
    return None


def _at(centre: np.ndarray, model: OutlineModel, camera: Camera) -> str:
    """A place seen on the table plane, named on the plane of the part's top face: "(x, y)" in metres."""
    x, y = poses_at_height(camera, np.r_[centre, 0.0], model.height)[0, :2]
    return f"({x:.3f}, {y:.3f})"
