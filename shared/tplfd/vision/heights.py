"""A part's height from the demonstrations: the plane on which its features move rigidly with the tool.

A pinhole sees a part's top face, h above the table, magnified about the camera's nadir: read on
the table plane, a frame 0.3 m off the nadir of a camera 1 m up is 15 mm off for h = 5 cm, by an
amount that changes with where the part lies. Where the tool works on a part (grasp, release,
trace) its point is fixed in the part's frame, so the right height is the one that makes the
demonstrated tool points most rigid in the frame across demonstrations at different places.

For a central camera the frame's origin seen on the plane h is affine in h, ``b_m(h) = b_m + h db_m``
(:mod:`tplfd.sim.optics` uses the same fact), and its orientation does not change (a central
projection between parallel planes is a homothety about the nadir). So, at each instant t of the
aligned demonstrations, the tool point in the frame, ``l_mt(h) = R_m^T (w_mt - b_m) - h R_m^T db_m =
u_mt - h v_m``, is least spread across the demonstrations m at the closed-form
``h_t = sum_m (u_mt - u_t)(v_m - v) / sum_m |v_m - v|^2``. The instants where the tool is rigid with
the part are those of least spread at their h_t; the part's height is the mean h_t over them.
Accuracy and what fails: docs/camera.md ("Part heights").
"""

from __future__ import annotations

import dataclasses

import numpy as np

from tplfd.errors import InputError
from tplfd.vision.camera import Camera

PROBE = 0.1                  # m: the second plane b_m(h) is measured on
MIN_LEVER = 0.02             # m of frame motion per m of height, across demonstrations: below it, unobservable
MAX_SPREAD = 0.003           # m: the tool is rigid with the part where its spread is below this
NEAR_BEST = 2.0              # instants within this factor of the least spread count as rigid
HEIGHT_RANGE = (-0.02, 0.5)  # m: heights outside are refused (a part below the table, above the camera)


@dataclasses.dataclass(frozen=True)
class HeightEstimate:
    """The height of one frame's plane above the table.

    height : metres above the table (0.0 when not inferred)
    spread : RMS spread (m) of the tool in the frame across demonstrations at that height, at the
        instants used (nan when not inferred; None in ``to_dict``, as JSON has no NaN)
    instants : how many instants of the aligned path were used
    reason : "rigid with the tool", or why the table's height was kept
    """

    height: float
    spread: float
    instants: int
    reason: str

    def to_dict(self) -> dict:
        fields = dataclasses.asdict(self)
        fields["spread"] = self.spread if np.isfinite(self.spread) else None
        return fields


def frame_height(camera: Camera, poses: np.ndarray, tool: np.ndarray, at_work: np.ndarray,
                 oriented: bool = True) -> HeightEstimate:
    """Infer the height of a frame's plane from where the tool works across the demonstrations.

    camera : the camera the frame was measured by
    poses : array, shape (M, 3)     the frame (x, y, angle) in each demonstration, seen on the table plane
    tool : array, shape (M, T, 3)   the aligned demonstrated tool points (base frame, metres)
    at_work : array, shape (T,)     bool, instants where the tool works (near the table or a switch)
    oriented : False for a frame without orientation (the hand): only its origin counts
    returns : HeightEstimate
    """
    poses, tool, at_work = np.asarray(poses, float), np.asarray(tool, float), np.asarray(at_work, bool)
    m_count = len(poses)
    if poses.shape != (m_count, 3) or tool.shape[0] != m_count or tool.ndim != 3 or tool.shape[2] != 3 \
            or at_work.shape != (tool.shape[1],):
        raise InputError(f"frame_height needs poses (M, 3), tool (M, T, 3), at_work (T,); got {poses.shape}, "
                         f"{tool.shape}, {at_work.shape}")
    if not camera.perspective:
        return HeightEstimate(0.0, float("nan"), 0, "the camera sees every height alike (top view)")
    if m_count < 3 or not at_work.any():
        return HeightEstimate(0.0, float("nan"), 0, "fewer than 3 demonstrations or no instant at work")
    b = poses[:, :2]
    db = (camera.pixel_to_table(camera.table_to_pixel(b), camera.table_z + PROBE) - b) / PROBE   # (M, 2)
    angle = poses[:, 2] if oriented else np.zeros(m_count)
    c, s = np.cos(angle), np.sin(angle)

    def local(vectors: np.ndarray) -> np.ndarray:      # R_m^T applied to (M, ..., 2)
        shape = (m_count,) + (1,) * (vectors.ndim - 2)
        cm, sm = c.reshape(shape), s.reshape(shape)
        return np.stack([cm * vectors[..., 0] + sm * vectors[..., 1], -sm * vectors[..., 0] + cm * vectors[..., 1]], -1)

    u = local(tool[:, at_work, :2] - b[:, None])          # (M, T', 2)
    v = local(db)                                         # (M, 2)
    du, dv = u - u.mean(axis=0), v - v.mean(axis=0)
    lever = float(np.sum(dv ** 2))
    if np.sqrt(lever / m_count) < MIN_LEVER:
        return HeightEstimate(0.0, float("nan"), 0, "the frame barely moves across the demonstrations: its "
                                                     "height does not show (and does not matter)")
    h_t = np.einsum("mtk,mk->t", du, dv) / lever         # (T',)
    residual = du - h_t[None, :, None] * dv[:, None, :]
    spread = np.sqrt(np.mean(np.sum(residual ** 2, axis=-1), axis=0))     # (T',) RMS over demonstrations
    best = float(spread.min())
    if best > MAX_SPREAD:
        return HeightEstimate(0.0, best, 0, f"the tool is nowhere rigid with the frame (least spread "
                                            f"{best * 1e3:.1f} mm at any height)")
    rigid = spread <= max(NEAR_BEST * best, 2e-4)
    height = float(h_t[rigid].mean())
    if not HEIGHT_RANGE[0] <= height <= HEIGHT_RANGE[1]:
        return HeightEstimate(0.0, best, int(rigid.sum()), f"the rigid fit puts it {height * 1e3:.0f} mm above "
                                                           "the table, outside the plausible range")
    used = np.sqrt(np.mean(np.sum((du - height * dv[:, None, :])[:, rigid] ** 2, axis=-1)))
    return HeightEstimate(height, float(used), int(rigid.sum()), "rigid with the tool")


def poses_at_height(camera: Camera, poses: np.ndarray, height: float) -> np.ndarray:
    """Frame poses seen on the table plane moved to the plane ``height`` above it (same pixel rays).

    poses : array, shape (M, 3) x, y, angle  ->  array, shape (M, 3)
    """
    poses = np.asarray(poses, dtype=float).reshape(-1, 3)
    if height == 0.0:
        return poses.copy()
    z = camera.table_z + height
    uv = camera.table_to_pixel(poses[:, :2])
    image_angle = camera.angle_to_image(poses[:, :2], poses[:, 2])
    return np.column_stack([camera.pixel_to_table(uv, z), camera.angle_to_table(uv, image_angle, z)])


def heights_text(heights: dict[str, dict]) -> str:
    """The inferred heights as ``tplfd teach`` and ``tplfd demo`` print them.

    Parameters
    ----------
    heights : dict of str to dict
        Frame name -> its :meth:`HeightEstimate.to_dict` (a model's or a teach reply's summary).

    Returns
    -------
    str
        ``"book 29.6 (rigid with the tool, spread 0.31 mm), table 0.0 (<why the table's was kept>)"``
        (mm), or ``"-"`` without frames.
    """
    return ", ".join(f"{name} {h['height'] * 1e3:.1f} ({h['reason']}"
                     + (f", spread {h['spread'] * 1e3:.2f} mm)" if h["instants"] else ")")
                     for name, h in heights.items()) or "-"
