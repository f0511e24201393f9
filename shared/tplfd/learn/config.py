"""One configuration type per learning stage, with the paper's defaults (section 3).

Every config validates itself in ``__post_init__`` and raises :class:`tplfd.errors.InputError`
naming the field and the value.
"""

from __future__ import annotations

import dataclasses

from tplfd.errors import InputError


def _require(ok: bool, message: str) -> None:
    if not ok:
        raise InputError(message)


FUSIONS = ("student_t", "gaussian")


@dataclasses.dataclass(frozen=True)
class GMMConfig:
    """TP-GMM EM (section 3.5) with PbDlib's defaults, and TP-GMR's fusion of the frames.

    Why these defaults (K's range, the Student-t fusion and its degrees of freedom):
    docs/learning.md.

    Parameters
    ----------
    n_components : "auto" or int
        Number of Gaussians K; "auto" picks K in ``auto_range`` by the BIC (see tpgmm.py).
    reg : float
        Added to the diagonal of every covariance (initialisation, M-step, GMR); > 0.
    min_steps, max_steps : int
        EM runs at least ``min_steps`` + 1 (and at least 2) and at most ``max_steps`` steps
        (PbDlib: 5, 100).
    tol : float
        Stop once the average log-likelihood grows by less than this (PbDlib: 1e-5).
    auto_range : (int, int)
        Smallest and largest K tried by ``n_components="auto"``.
    fusion : {"student_t", "gaussian"}
        How TP-GMR fuses the frames. "gaussian" is the paper's product of Gaussians (eqs. 17-18);
        "student_t" reads each frame's Gaussian as a Student-t and lowers the weight of a frame
        where it disagrees with the others (tplfd.learn.gaussian.student_t_weights).
    fusion_dof : float
        Degrees of freedom of "student_t", > 0.
    fusion_smoothing : float
        In [0, 1). "student_t": the frames' weights are smoothed over time by a Gaussian kernel
        this fraction of the task's duration wide (0: not smoothed).

    Raises
    ------
    InputError
        Naming the field and the value, if one is out of range.
    """

    n_components: int | str = "auto"
    reg: float = 1e-5
    min_steps: int = 5
    max_steps: int = 100
    tol: float = 1e-5
    auto_range: tuple[int, int] = (4, 40)
    fusion: str = "student_t"
    fusion_dof: float = 1.0
    fusion_smoothing: float = 0.05

    def __post_init__(self) -> None:
        k = self.n_components
        _require(k == "auto" or (isinstance(k, int) and not isinstance(k, bool) and k >= 1),
                 f"n_components must be 'auto' or an int >= 1, got {k!r}")
        _require(self.reg > 0, f"reg must be > 0, got {self.reg!r}")
        _require(0 <= self.min_steps < self.max_steps,
                 f"need 0 <= min_steps < max_steps, got {self.min_steps!r}, {self.max_steps!r}")
        _require(self.tol >= 0, f"tol must be >= 0, got {self.tol!r}")
        bounds = self.auto_range
        _require(isinstance(bounds, (tuple, list)) and len(bounds) == 2
                 and all(isinstance(k, int) and not isinstance(k, bool) for k in bounds)
                 and 1 <= bounds[0] <= bounds[1],
                 f"auto_range must be two ints (lo, hi) with 1 <= lo <= hi, got {self.auto_range!r}")
        _require(self.fusion in FUSIONS, f"fusion must be one of {FUSIONS}, got {self.fusion!r}")
        _require(isinstance(self.fusion_dof, (int, float)) and not isinstance(self.fusion_dof, bool)
                 and self.fusion_dof > 0, f"fusion_dof must be a number > 0, got {self.fusion_dof!r}")
        _require(0 <= self.fusion_smoothing < 1, f"fusion_smoothing must be in [0, 1), got {self.fusion_smoothing!r}")


@dataclasses.dataclass(frozen=True)
class GroupingConfig:
    """Grouping redundant frames (section 3.4, Algorithm 1).

    Parameters
    ----------
    eps : float
        Initial threshold of the sigma/mean test (paper: 0.05).
    step : float
        Increment of eps while there are more than ``maxlead`` lead frames (paper: 0.01).
    maxlead : int
        Largest number of lead frames (paper: 25).
    angle_floor : float
        Radians. The angle test divides by max(|mean relative angle|, angle_floor); it equals the
        paper's sigma/mean wherever |mean| >= angle_floor (see grouping.py).

    Raises
    ------
    InputError
        Naming the field and the value, if one is out of range.
    """

    eps: float = 0.05
    step: float = 0.01
    maxlead: int = 25
    angle_floor: float = 1.0

    def __post_init__(self) -> None:
        _require(self.eps > 0, f"eps must be > 0, got {self.eps!r}")
        _require(self.step > 0, f"step must be > 0, got {self.step!r}")
        _require(isinstance(self.maxlead, int) and self.maxlead >= 1,
                 f"maxlead must be an int >= 1, got {self.maxlead!r}")
        _require(self.angle_floor > 0, f"angle_floor must be > 0, got {self.angle_floor!r}")


@dataclasses.dataclass(frozen=True)
class RelevanceConfig:
    """Removing irrelevant frames (section 3.6, Algorithm 2).

    Parameters
    ----------
    n_relevant : int
        nbRelev, the number of relevant frames kept (paper: 2).
    iter_period : int or None
        iterPeriod, iterations between updates; None means P, the number of lead frames.
    iter_tot : int or None
        iterTot, total iterations; None means 10 * P * n_relevant.
    seed : int or None
        Seed of the random disturbances and demonstration choices (default 0: the same
        demonstrations teach the same frames every run; None draws a fresh seed from the OS each
        run, so the frames chosen can differ from run to run).

    Raises
    ------
    InputError
        Naming the field and the value, if one is out of range.
    """

    n_relevant: int = 2
    iter_period: int | None = None
    iter_tot: int | None = None
    seed: int | None = 0

    def __post_init__(self) -> None:
        _require(isinstance(self.n_relevant, int) and self.n_relevant >= 1,
                 f"n_relevant must be an int >= 1, got {self.n_relevant!r}")
        for name in ("iter_period", "iter_tot"):
            value = getattr(self, name)
            _require(value is None or (isinstance(value, int) and value >= 1),
                     f"{name} must be None or an int >= 1, got {value!r}")

    def resolved(self, n_frames: int) -> tuple[int, int]:
        """Algorithm 2's iteration counts for ``n_frames`` lead frames, defaults filled in.

        Parameters
        ----------
        n_frames : int
            P, the number of lead frames.

        Returns
        -------
        iter_period, iter_tot : int
            Iterations between updates of the policy, and in all.
        """
        period = self.iter_period if self.iter_period is not None else n_frames
        total = self.iter_tot if self.iter_tot is not None else 10 * n_frames * self.n_relevant
        return period, total


@dataclasses.dataclass(frozen=True)
class CutInConfig:
    """B-spline cut-in (section 3.8).

    Parameters
    ----------
    n_spatial : int
        Path columns after time that span the x-y-z space of the cut-in (3: x, y, z).
    min_speed : float
        Metres per second; the new segment's speed never drops below this, so a path that pauses
        at the cut-in point still gets a finite joining segment.

    Raises
    ------
    InputError
        Naming the field and the value, if one is out of range.
    """

    n_spatial: int = 3
    min_speed: float = 1e-3

    def __post_init__(self) -> None:
        _require(isinstance(self.n_spatial, int) and self.n_spatial >= 1,
                 f"n_spatial must be an int >= 1, got {self.n_spatial!r}")
        _require(self.min_speed > 0, f"min_speed must be > 0, got {self.min_speed!r}")
