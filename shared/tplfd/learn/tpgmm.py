"""The task-parameterised GMM: fit by EM (section 3.5), reproduce by TP-GMR (section 3.7).

Columns of every array: time first, then the D task dimensions (x, y, z, g for our paths).

    model = TPGMM(n_components="auto").fit(data, A, b, oriented)   # data (M, T, 1+D)
    mu, sigma = model.reproduce(A_new, b_new, t)                    # (T, D), (T, D, D)

``n_components="auto"`` chooses K by the BIC (Bayesian information criterion) over
``GMMConfig.auto_range``: one EM per candidate K, on a coarse grid from the largest K down, then
bisected around the best grid point (component_search.py; it assumes the BIC has one minimum
over K); deterministic. What it picks, and why the BIC leans to more components: docs/learning.md.

Orientation-less frames (``oriented[p] == False``) are modelled with ring Gaussians (ring.py).

The tool's yaw (``n_yaw=2``: the last two task columns are (cos n yaw, sin n yaw), yaw.py) is
modelled by the oriented frames only: the ring frames' blocks leave these columns out, and in
TP-GMR their Gaussians have no say on them (precision ``_NO_SAY``). EM runs on the position
alone; the yaw columns are then regressed on the position within each of its Gaussians, under
EM's final responsibilities (em.extend_by_regression), so the mixture's position blocks are those
of the position-only model (EM on all columns moved them: docs/learning.md). In TP-GMR each frame's position and
yaw are fused apart (their marginals), each with Student-t weights of its own (found on the
position, and on the yaw): the position path is the position-only model's, a disagreement on the
yaw does not move it, and a frame far off on the position keeps its say on the yaw
(docs/learning.md: the hand-over's release).

Fusion of the frames (``GMMConfig.fusion``). The paper multiplies the frames' Gaussians (eqs.
17-18). Each frame's covariance comes from a handful of demonstrations, so in some direction it is
too small: in a new scene whose relative pose of the parts lies beyond the demonstrated ones, a
frame that does not carry this stretch of the path (the table at the glue line, the box at the
grasp) then pulls the path off the part that does (docs/learning.md). "student_t"
(the default) reads each frame's Gaussian as a Student-t with ``fusion_dof`` degrees of freedom
and fuses by the most likely point of their product (iteratively reweighted products,
gaussian.student_t_weights): where the frames agree the weights are equal and the result is the
paper's product; where one frame is far from where a confident frame puts the point, its weight
falls. The weights are found on a time grid and smoothed over time (``fusion_smoothing``). A
frame may also act over a time window only (``set_window``: the transfer frame, transfer.py).

Reproducing with a subset of the frames (the RL loop of Algorithm 2) is cheap: GMR on t is
computed once per t for every frame (``condition``) and only the frames' mapping and the product of
Gaussians is done per call.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np
from scipy.ndimage import gaussian_filter1d

from tplfd.errors import InputError
from tplfd.learn import checks, ring
from tplfd.learn.component_search import search_minimum
from tplfd.learn.config import GMMConfig
from tplfd.learn.em import FitReport, Mixture, Progress, bic, e_step, extend_by_regression, fit_em
from tplfd.learn.frames import bearing, ring_features, seen_from_frames
from tplfd.learn.gaussian import product, student_t_weights
from tplfd.learn.gmr import activations, condition_on_time

_FORMAT_VERSION = 1
_AUTO_PATIENCE = 2        # "auto": the coarse pass stops after this many worse grid points in a row
_PAPER_FUSION = {"kind": "gaussian", "dof": 1.0, "smoothing": 0.0}   # models saved before "fusion" was written
_WEIGHT_GRID = 64        # time samples on which the frames' fusion weights are found
_CACHE_SIZE = 16          # one entry per demonstration's time vector is enough for Algorithm 2
_NO_SAY = 1e-6            # precision of a ring frame's Gaussian on the yaw columns (unit circle)


@dataclasses.dataclass(frozen=True)
class Conditionals:
    """GMR on t of every frame, in the frames' own coordinates.

    t : (T,);  mu : (P_o, T, D) and precision : (P_o, T, D, D) of the oriented frames;
    ring_mu : (P_r, T, D-1), ring_sigma : (P_r, T, D-1, D-1), ring_bearing : (P_r, T) of the ring
    frames (columns r, z, g, ...; the bearing is the fallback direction, see ring.py).
    """

    t: np.ndarray
    mu: np.ndarray
    precision: np.ndarray
    ring_mu: np.ndarray
    ring_sigma: np.ndarray
    ring_bearing: np.ndarray


class TPGMM:
    """Task-parameterised Gaussian mixture model (section 3.5), reproduced by TP-GMR (section 3.7).

    Parameters
    ----------
    n_components : "auto" or int
        Number of Gaussians K; "auto" picks K by the BIC over ``GMMConfig.auto_range``.
        Ignored when ``config`` is given.
    reg : float
        Added to the diagonal of every covariance. Ignored when ``config`` is given.
    seed : int or None
        Accepted for a stable API; EM here is deterministic (time-based initialisation).
    config : GMMConfig or None
        All EM and fusion settings; None: ``GMMConfig(n_components, reg)``.

    Attributes
    ----------
    report : FitReport or None
        What EM did (converged, n_steps, log_likelihood, bic), after ``fit``.
    n_frames, n_dims : int
        P frames and D task dimensions, after ``fit``.
    oriented : ndarray of bool, shape (P,)
        False for the orientation-less (ring) frames, after ``fit``.
    """

    def __init__(self, n_components: int | str = "auto", reg: float = 1e-5, seed: int | None = None,
                 config: GMMConfig | None = None):
        self.config = config if config is not None else GMMConfig(n_components=n_components, reg=reg)
        self.seed = seed
        self.report: FitReport | None = None
        self._mix: Mixture | None = None
        self._cache: dict[bytes, Conditionals] = {}

    # ---------------------------------------------------------------- fit
    def fit(self, data, A, b, oriented=None, progress: Progress | None = None,
            n_yaw: int = 0) -> "TPGMM":
        """Fit the model to M demonstrations seen from P frames each (EM, section 3.5).

        Parameters
        ----------
        data : ndarray, shape (M, T, 1+D)
            The demonstrations, time (s) in column 0, then x, y, z (m), g, ...; M >= 2.
        A : ndarray, shape (M, P, 1+D, 1+D)
            The frames' linear parts in each demonstration.
        b : ndarray, shape (M, P, 1+D)
            The frames' offsets in each demonstration.
        oriented : ndarray of bool, shape (P,), or None
            False for an orientation-less frame (ring Gaussian); None: all oriented.
        progress : callable(step, total, message) or None
            Called as EM advances.
        n_yaw : {0, 2}
            2 when the last two task columns are the yaw's (cos, sin) (yaw.py), which the ring
            frames do not model.

        Returns
        -------
        TPGMM
            ``self``, fitted.

        Raises
        ------
        InputError
            If the arrays' shapes disagree, hold fewer than 2 demonstrations or are not finite,
            or no K of ``auto_range`` can be initialised.
        """
        data = checks.finite_array("data", data, ndim=3)
        n_demos, n_points, dim = data.shape
        if n_demos < 2:
            raise InputError(f"data must hold at least 2 demonstrations, got {n_demos}")
        if n_points < 2 or dim < 2:
            raise InputError(f"data must have shape (M, T>=2, 1+D>=2), got {data.shape}")
        A = np.asarray(A)
        if A.ndim != 4 or A.shape[1] < 1:
            raise InputError(f"A must have shape (M, P>=1, 1+D, 1+D), got {A.shape}")
        A, b = checks.frames(A, b, (n_demos, A.shape[1]), dim)
        n_frames = A.shape[1]
        oriented = self._check_oriented(oriented, n_frames, dim)
        if n_yaw not in (0, 2) or dim - 1 - n_yaw < 2:
            raise InputError(f"n_yaw must be 0 or 2 with x and y before it, got {n_yaw} of {dim - 1} columns")

        X = seen_from_frames(data, A, b)                                   # (P, N, 1+D)
        d = dim - n_yaw                                                    # t and the position
        blocks = [X[oriented][..., :d], ring_features(X[~oriented][..., :d])]
        t = X[0, :, 0]
        mix, report = self._fit_components(blocks, t, progress)          # on the position only
        resp, _ = e_step(blocks, mix)
        if n_yaw:                  # the yaw regressed within the position's Gaussians (docstring)
            mu, sigma = extend_by_regression(mix.mu[0], mix.sigma[0], X[oriented][..., :d],
                                             X[oriented][..., d:], resp, self.config.reg)
            mix = Mixture(mix.priors, [mu, mix.mu[1]], [sigma, mix.sigma[1]])

        self.oriented, self.n_frames, self.n_dims, self.n_yaw = oriented, n_frames, dim - 1, n_yaw
        self._mix, self.report = mix, report
        self._ring_phi = ring.component_bearings(bearing(X[~oriented]), resp)
        self._index_in_block = _index_in_block(oriented)
        self.windows = np.tile([-np.inf, np.inf], (n_frames, 1))
        self._cache = {}
        return self

    def set_window(self, frame: int, start: float, end: float) -> None:
        """Let ``frame`` act in TP-GMR only over times [start, end].

        The frame's weight fades in and out over ``fusion_smoothing`` of the components' time
        span; after ``fit`` every frame acts over all times.

        Parameters
        ----------
        frame : int
            Index of the frame, in [0, P).
        start, end : float
            The window, s; ``start < end``.

        Raises
        ------
        InputError
            If the model is not fitted, the frame does not exist or ``start >= end``.
        """
        self._require_fitted()
        if not (0 <= frame < self.n_frames and start < end):
            raise InputError(f"window of frame {frame} over [{start}, {end}]: need a frame in "
                             f"[0, {self.n_frames}) and start < end")
        self.windows[frame] = (start, end)

    @staticmethod
    def _check_oriented(oriented, n_frames: int, dim: int) -> np.ndarray:
        if oriented is None:
            return np.ones(n_frames, dtype=bool)
        arr = np.asarray(oriented)
        if arr.shape != (n_frames,) or arr.dtype != bool:
            raise InputError(f"oriented must be a bool array of shape ({n_frames},), "
                             f"got {arr.dtype} {arr.shape}")
        if not arr.all() and dim < 3:
            raise InputError("orientation-less frames (oriented=False) need x and y columns: D >= 2")
        return arr

    def _fit_components(self, blocks, t, progress) -> tuple[Mixture, FitReport]:
        k = self.config.n_components
        if k != "auto":
            return fit_em(blocks, t, k, self.config, progress)
        fits: dict[int, tuple[Mixture, FitReport]] = {}

        def score(candidate: int) -> float | None:
            try:
                fits[candidate] = fit_em(blocks, t, candidate, self.config, progress)
            except InputError:        # too few points per time bin for this K
                return None
            return bic(blocks, fits[candidate][0])

        lo, hi = self.config.auto_range
        try:
            best, scores = search_minimum(score, lo, hi, _AUTO_PATIENCE)
        except InputError:
            raise InputError(f"no K in auto_range {self.config.auto_range} can be initialised on "
                             f"{t.size} points") from None
        mix, report = fits[best]
        return mix, dataclasses.replace(report, bic=scores)

    # ---------------------------------------------------------------- reproduce
    @property
    def n_components(self) -> int:
        self._require_fitted()
        return int(self._mix.priors.size)

    def _require_fitted(self) -> None:
        if self._mix is None:
            raise InputError("the TPGMM is not fitted: call fit() or TPGMM.from_dict() first")

    def condition(self, t) -> Conditionals:
        """GMR on t for every frame (eqs. 19-24), in the frames' own coordinates.

        Cached for the last few ``t`` (Algorithm 2 reproduces the same times many times).

        Parameters
        ----------
        t : ndarray, shape (T,)
            Times, s.

        Returns
        -------
        Conditionals
            Per oriented frame the means (P_o, T, D) and precisions (P_o, T, D, D); per ring frame
            its ring means, covariances and bearings.

        Raises
        ------
        InputError
            If the model is not fitted or ``t`` is not a finite 1-D array.
        """
        self._require_fitted()
        t = checks.finite_array("t", t, ndim=1)
        key = t.tobytes()
        if key in self._cache:
            return self._cache[key]
        mix, reg = self._mix, self.config.reg
        mu, sigma = condition_on_time(mix.priors, mix.mu[0], mix.sigma[0], t, reg)   # eqs. 19-24
        ring_mu, ring_sigma = condition_on_time(mix.priors, mix.mu[1], mix.sigma[1], t, reg)
        h = activations(mix.priors, mix.mu[1], mix.sigma[1], t)
        if len(self._cache) >= _CACHE_SIZE:
            self._cache.pop(next(iter(self._cache)))
        self._cache[key] = Conditionals(t, mu, np.linalg.inv(sigma), ring_mu, ring_sigma,
                                        ring.mixed_bearing(h, self._ring_phi))
        return self._cache[key]

    def reproduce(self, A, b, t, frames: Sequence[int] | None = None) -> tuple[np.ndarray, np.ndarray]:
        """TP-GMR path for new frames (section 3.7, eqs. 17-24).

        Parameters
        ----------
        A : ndarray, shape (Q, 1+D, 1+D)
            The new frames' linear parts: all P (``frames=None``) or those named by ``frames``,
            in that order.
        b : ndarray, shape (Q, 1+D)
            The new frames' offsets, in the same order.
        t : ndarray, shape (T,)
            Times, s.
        frames : sequence of int or None
            Q distinct frame indices; None: all P frames.

        Returns
        -------
        mu : ndarray, shape (T, D)
            The path's mean at each time (x, y, z in m, g, ...).
        sigma : ndarray, shape (T, D, D)
            Its covariance.

        Raises
        ------
        InputError
            If the model is not fitted, or ``frames``, ``A``, ``b`` or ``t`` are malformed.
        """
        self._require_fitted()
        frames = self._check_frames(frames)
        A, b = checks.frames(A, b, (frames.size,), self.n_dims + 1)
        mus, precisions = self._frame_gaussians(A, b, t, frames)
        weights = np.repeat(self._window_weights(t, frames)[..., None], self.n_dims, axis=-1)   # (Q, T, D)
        if self.config.fusion == "student_t" and frames.size > 1:
            weights = weights * self._frame_weights(A, b, t, frames)
        # the precisions are block diagonal (position, yaw: _decoupled), so each block is scaled by its weight
        return product(mus, precisions * weights[..., :, None])            # eqs. 17-18

    def yaw_moments(self, t, frames: Sequence[int] | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Each used oriented frame's Gaussian of the yaw columns at t (GMR on t, eqs. 19-24), in the
        frame's own coordinates (a rotation by the frame's angle moves the mean, not its spread);
        ring frames carry no yaw and are left out.

        Parameters
        ----------
        t : ndarray, shape (T,)
            Times, s.
        frames : sequence of int or None
            Distinct frame indices, as in :meth:`reproduce`; None: all P frames.

        Returns
        -------
        mu : ndarray, shape (Q_o, T, n_yaw)
            The mean of (cos n yaw, sin n yaw) relative to each of the Q_o oriented frames used.
        sigma : ndarray, shape (Q_o, T, n_yaw, n_yaw)
            Its covariance (the spread of the demonstrated yaws relative to the frame at t).
        acting : ndarray, shape (Q_o, T), bool
            Inside the frame's time window (:meth:`set_window`).

        Raises
        ------
        InputError
            If the model is not fitted, carries no yaw, or ``frames`` or ``t`` are malformed.
        """
        self._require_fitted()
        if not self.n_yaw:
            raise InputError("this TPGMM carries no yaw (n_yaw = 0)")
        frames = self._check_frames(frames)
        frames = frames[self.oriented[frames]]
        cond = self.condition(t)
        sigma = np.linalg.inv(cond.precision[self._index_in_block[frames]])
        mu = cond.mu[self._index_in_block[frames]]
        acting = self._window_weights(cond.t, frames) > 0.5
        return mu[..., -self.n_yaw:], sigma[..., -self.n_yaw:, -self.n_yaw:], acting

    def _time_span(self) -> tuple[float, float]:
        """The first and last of the components' time centres, s."""
        block = 0 if self._mix.mu[0].shape[0] else 1
        centres = self._mix.mu[block][0, :, 0]                              # (K,)
        return float(centres.min()), float(centres.max())

    def _output_order(self, frames: np.ndarray) -> np.ndarray:
        """The frames in the order of _frame_gaussians' output: oriented first, then ring."""
        is_oriented = self.oriented[frames]
        return np.r_[frames[is_oriented], frames[~is_oriented]]

    def _window_weights(self, t, frames: np.ndarray) -> np.ndarray:
        """(Q, T) in [0, 1]: 1 inside each frame's window (set_window), faded to 0 outside it."""
        t = checks.finite_array("t", t, ndim=1)
        windows = self.windows[self._output_order(frames)]                  # (Q, 2)
        start, end = self._time_span()
        fade = max(self.config.fusion_smoothing * (end - start), 1e-9)
        inside = np.minimum(t[None] - windows[:, :1], windows[:, 1:] - t[None]) / fade   # > 0 inside
        return np.clip(0.5 + inside, 0.0, 1.0)

    def _frame_gaussians(self, A, b, t, frames: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Each used frame's Gaussian of the path at t, in the robot's coordinates (eq. 17's terms).

        Returns mu : (Q, T, D) and precision : (Q, T, D, D), oriented frames first, then ring frames.
        """
        cond = self.condition(t)
        A_s, b_s = A[:, 1:, 1:], b[:, 1:]
        A_inv = np.linalg.inv(A_s)
        is_oriented = self.oriented[frames]
        pos = self._index_in_block[frames]

        mus, precisions = [], []
        if is_oriented.any():
            Ao, bo, Ao_inv = A_s[is_oriented], b_s[is_oriented], A_inv[is_oriented]
            mus.append(np.einsum("qij,qtj->qti", Ao, cond.mu[pos[is_oriented]]) + bo[:, None])
            # A^-T P A^-1 per frame and time, by matmul (a three-operand einsum loops over all four
            # indices: 8 ms of the 20 ms of a pick_place reproduction)
            precisions.append(np.swapaxes(Ao_inv, 1, 2)[:, None] @ cond.precision[pos[is_oriented]]
                              @ Ao_inv[:, None])
        if not is_oriented.all():
            mu_r, prec_r = self._ring_as_normal(cond, pos[~is_oriented], A_s[~is_oriented],
                                                b_s[~is_oriented], A_inv[~is_oriented], mus, precisions)
            mus.append(mu_r)
            precisions.append(prec_r)
        return np.concatenate(mus), self._decoupled(np.concatenate(precisions))

    def _decoupled(self, precision: np.ndarray) -> np.ndarray:
        """Precisions (..., D, D) of the position and the yaw taken apart (their marginals), so that
        the fusion puts the position where it would be without the yaw, and the yaw likewise."""
        if not self.n_yaw:
            return precision
        d = self.n_dims - self.n_yaw
        sigma = np.linalg.inv(precision)
        out = np.zeros_like(precision)
        out[..., :d, :d] = np.linalg.inv(sigma[..., :d, :d])
        out[..., d:, d:] = np.linalg.inv(sigma[..., d:, d:])
        return out

    def _frame_weights(self, A, b, t, frames: np.ndarray) -> np.ndarray:
        """Weights (Q, T, D) of the frames in the product (gaussian.student_t_weights), one per
        column: the position's found on the position, the yaw's on the yaw (each block of columns its
        own robust fusion: a frame far off on the position, the package's at a hand-over's release, may
        still know the yaw, and a frame far off on the yaw, the transfer frame there, loses its say on it).

        Found on a grid over the components' time span, then smoothed over time by a Gaussian kernel
        of ``fusion_smoothing`` x that span: where two frames disagree on the way between parts,
        unsmoothed weights hand the path from one frame to the other within a few samples (a jump).
        """
        grid = np.linspace(*self._time_span(), _WEIGHT_GRID)
        mus, precisions = self._frame_gaussians(A, b, grid, frames)
        precisions = precisions * self._window_weights(grid, frames)[..., None, None]
        d = self.n_dims - self.n_yaw
        blocks = [slice(0, d)] + ([slice(d, self.n_dims)] if self.n_yaw else [])
        width = self.config.fusion_smoothing * (_WEIGHT_GRID - 1)
        t = checks.finite_array("t", t, ndim=1)
        out = np.empty((len(mus), t.size, self.n_dims))
        for block in blocks:
            log_w = np.log(student_t_weights(mus[..., block], precisions[..., block, block],
                                             self.config.fusion_dof))                            # (Q, G)
            if width > 0:
                log_w = gaussian_filter1d(log_w, width, axis=1, mode="nearest")
            out[..., block] = np.exp(np.stack([np.interp(t, grid, lw) for lw in log_w]))[..., None]
        return out

    def _ring_as_normal(self, cond, pos, A_s, b_s, A_inv, mus, precisions):
        """Ring frames' Gaussians cut where the oriented frames put the path (ring.py)."""
        phi = cond.ring_bearing[pos]                                       # (R, T)
        u = np.stack([np.cos(phi), np.sin(phi)], axis=-1)
        if mus:
            m_o, _ = product(np.concatenate(mus), np.concatenate(precisions))   # (T, D)
            d = np.einsum("rij,rtj->rti", A_inv, m_o[None] - b_s[:, None])[..., :2]
            norm = np.linalg.norm(d, axis=-1, keepdims=True)
            u = np.where(norm > 1e-9, d / np.maximum(norm, 1e-300), u)
        mu, sigma = ring.to_normal(cond.ring_mu[pos], cond.ring_sigma[pos], u)
        d = mu.shape[-1]                                                   # D - n_yaw: no yaw
        mu = np.einsum("rij,rtj->rti", A_s[:, :d, :d], mu) + b_s[:, None, :d]
        sigma = A_s[:, None, :d, :d] @ sigma @ np.swapaxes(A_s[:, None, :d, :d], 2, 3)
        if not self.n_yaw:
            return mu, np.linalg.inv(sigma)
        full_mu = np.zeros((*mu.shape[:-1], self.n_dims))
        full_mu[..., :d] = mu
        precision = np.zeros((*sigma.shape[:-2], self.n_dims, self.n_dims))
        precision[..., :d, :d] = np.linalg.inv(sigma)
        precision[..., range(d, self.n_dims), range(d, self.n_dims)] = _NO_SAY
        return full_mu, precision

    def _check_frames(self, frames) -> np.ndarray:
        if frames is None:
            return np.arange(self.n_frames)
        arr = np.asarray(frames)
        if arr.ndim != 1 or arr.size == 0 or not np.issubdtype(arr.dtype, np.integer):
            raise InputError(f"frames must be a non-empty 1-D sequence of frame indices, got {frames!r}")
        if np.any((arr < 0) | (arr >= self.n_frames)) or np.unique(arr).size != arr.size:
            raise InputError(f"frames must be distinct indices in [0, {self.n_frames}), got {arr.tolist()}")
        return arr

    # ---------------------------------------------------------------- persistence
    def to_dict(self) -> dict:
        """The fitted model's parameters as plain JSON types; ``TPGMM.from_dict`` restores it.

        Returns
        -------
        dict
            Format version, priors, means, covariances, ring bearings, windows, fusion, report.
        """
        self._require_fitted()
        mix, report = self._mix, self.report
        return {
            "format": _FORMAT_VERSION,
            "reg": self.config.reg,
            "n_dims": self.n_dims,
            "n_yaw": self.n_yaw,
            "oriented": self.oriented.tolist(),
            "priors": mix.priors.tolist(),
            "mu": [m.tolist() for m in mix.mu],
            "sigma": [s.tolist() for s in mix.sigma],
            "ring_bearing": self._ring_phi.tolist(),
            "windows": [[None if np.isinf(v) else float(v) for v in w] for w in self.windows],
            "fusion": {"kind": self.config.fusion, "dof": self.config.fusion_dof,
                       "smoothing": self.config.fusion_smoothing},
            "report": {"converged": report.converged, "n_steps": report.n_steps,
                       "log_likelihood": report.log_likelihood.tolist(),
                       "bic": {str(k): v for k, v in report.bic.items()}},
        }

    @classmethod
    def from_dict(cls, d: dict) -> "TPGMM":
        """The model ``to_dict()`` wrote.

        Parameters
        ----------
        d : dict
            ``to_dict()``'s output (parsed JSON).

        Returns
        -------
        TPGMM
            The fitted model.

        Raises
        ------
        InputError
            If the format version differs or a field is missing or malformed.
        """
        try:
            if d["format"] != _FORMAT_VERSION:
                raise InputError(f"model format {d['format']!r} is not {_FORMAT_VERSION}")
            priors = np.asarray(d["priors"], dtype=float)
            oriented = np.asarray(d["oriented"], dtype=bool)
            n_dims = int(d["n_dims"])
            n_yaw = int(d.get("n_yaw", 0))
            k = priors.size
            shapes = [(int(oriented.sum()), k, n_dims + 1), (int((~oriented).sum()), k, n_dims - n_yaw)]
            mu = [np.asarray(m, dtype=float).reshape(s) for m, s in zip(d["mu"], shapes)]
            sigma = [np.asarray(m, dtype=float).reshape(*s, s[-1]) for m, s in zip(d["sigma"], shapes)]
            phi = np.asarray(d["ring_bearing"], dtype=float).reshape(shapes[1][0], k)
            rep = d["report"]
            report = FitReport(bool(rep["converged"]), int(rep["n_steps"]),
                               np.asarray(rep["log_likelihood"], dtype=float), k,
                               {int(key): float(v) for key, v in rep["bic"].items()})
            fusion = d.get("fusion", _PAPER_FUSION)
            model = cls(config=GMMConfig(n_components=k, reg=float(d["reg"]), fusion=fusion["kind"],
                                         fusion_dof=float(fusion["dof"]),
                                         fusion_smoothing=float(fusion["smoothing"])))
            windows = d.get("windows") or [[None, None]] * oriented.size
            model.windows = np.array([[-np.inf if lo is None else lo, np.inf if hi is None else hi]
                                      for lo, hi in windows], dtype=float).reshape(oriented.size, 2)
        except (KeyError, TypeError, ValueError, AttributeError, IndexError) as exc:
            if isinstance(exc, InputError):
                raise
            raise InputError(f"malformed TPGMM dict: {type(exc).__name__}: {exc}") from None
        model._mix, model.report = Mixture(priors, mu, sigma), report
        model.oriented, model.n_frames, model.n_dims, model.n_yaw = oriented, oriented.size, n_dims, n_yaw
        model._ring_phi = phi
        model._index_in_block = _index_in_block(oriented)
        return model


def _index_in_block(oriented: np.ndarray) -> np.ndarray:
    """Position of every frame within its block (oriented or ring), shape (P,)."""
    index = np.empty(oriented.size, dtype=int)
    index[oriented] = np.arange(oriented.sum())
    index[~oriented] = np.arange((~oriented).sum())
    return index
