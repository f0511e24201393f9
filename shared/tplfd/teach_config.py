"""The teach flow's configuration: one config per stage (paper defaults, section 3) and the flow's own
settings, read from a TOML file's tables (``tplfd teach --config``, ``tplfd config``)."""

from __future__ import annotations

import dataclasses

import numpy as np

from tplfd import config as config_files
from tplfd.errors import InputError
from tplfd.learn import CutInConfig, GMMConfig, GroupingConfig, RelevanceConfig
from tplfd.vision import VisionConfig


@dataclasses.dataclass(frozen=True)
class TeachConfig:
    """Everything the teach flow needs, one config per stage (paper defaults, section 3).

    Why some defaults are what they are (the task cost, the smoothing budget): docs/learning.md.

    Parameters
    ----------
    vision, gmm, grouping, relevance, cut_in : VisionConfig, GMMConfig, GroupingConfig, RelevanceConfig, CutInConfig
        The stages' configs; ``relevance.n_relevant`` must keep its default (nbRelev is
        ``n_relevant`` here).
    n_points : int
        Samples per resampled demonstration (T of the TP-GMM data), >= 10.
    n_relevant : int or "auto"
        nbRelev of Algorithm 2 (paper: 2), or "auto": the smallest number of frames whose
        reproduction cost (eq. 14, averaged over the demonstrations) is within ``auto_tolerance``
        of the best over 1..``auto_max`` frames.
    auto_max : int
        The most frames ``n_relevant="auto"`` tries.
    auto_tolerance : float
        Relative: how far above the best cost the chosen number of frames may be.
    relevance_method : {"auto", "rl", "exact"}
        "rl" (Algorithm 2), "exact" (score every combination), or "auto": exact when
        C(P, nbRelev) * M reproductions are within Algorithm 2's iterTot or
        ``tplfd.learn.selection.EXACT_REPRODUCTIONS`` (1000), else "rl".
    relevance_cost : {"task", "path"}
        "task": eq. 14 over the whole path averaged with eq. 14 where the tool works (at the
        parts, around the gripper switches: tplfd.learn.align.where_the_path_matters); "path":
        eq. 14 alone, the paper's.
    components : {"held_out", "bic"}
        How K of the reproducing model (the relevant frames) is chosen when
        ``gmm.n_components`` is "auto": leave-one-demonstration-out error at the parts
        (tplfd.learn.held_out), or the BIC (as for the all-frames model of Algorithm 2).
    hands : {"auto", "off", "require"}
        "auto": a hand frame when a hand is found in every demonstration.
    work_height : float
        m above the table below which the tool works at the parts: the key events of the
        alignment (tplfd.learn.align) and the cut-in's approach rule.
    smoothing_accel : float
        m/s^2 at the simulator's pace (scaled by the path's own pace, L/D^2): the acceleration
        that costs as much as one standard deviation off TP-GMR's mean in the smoothest path
        (tplfd.learn.smoothing); 0: TP-GMR's mean as it is.
    transfer_frame : bool
        When every demonstration grasps and then releases, the reproducing TP-GMM also gets the
        transfer frame (grasp to release, tplfd.learn.transfer), acting from the lift above the
        grasp to the arrival above the release (``work_height``).
    yaw : bool
        Learn the tool's yaw when the demonstrations carry it (tplfd.learn.yaw); False: the
        position-only model of the paper, the tool at its fixed orientation.
    outline_frames : bool
        Candidate frames from the outlines of the matte parts, and of the textured ones no
        keypoints carry, too (tplfd.vision.outline), in one pool with the keypoint frames
        (Algorithms 1 and 2).
    max_held_out_mm : float
        mm; teach refuses a model whose leave-one-demonstration-out reproduction misses the parts
        by more than this on average, naming the working points no frame explains; 0: no check.
        ``teach(force=True)`` (``tplfd teach --force``) warns instead.

    Raises
    ------
    InputError
        Naming the field and the value, if one is out of range.
    """

    vision: VisionConfig = VisionConfig()
    # Task paths with ~10 segments and pauses need many Gaussians: with at most 8 the corners at
    # the grasp are cut by ~7 mm; K up to 40 (BIC-chosen) brings them under 2 mm (see the README).
    gmm: GMMConfig = GMMConfig(auto_range=(4, 40))
    grouping: GroupingConfig = GroupingConfig()
    relevance: RelevanceConfig = RelevanceConfig()
    cut_in: CutInConfig = CutInConfig()
    n_points: int = 200
    n_relevant: int | str = 2
    auto_max: int = 4
    auto_tolerance: float = 0.1
    relevance_method: str = "auto"
    relevance_cost: str = "task"
    components: str = "held_out"
    hands: str = "auto"
    work_height: float = 0.07
    smoothing_accel: float = 0.5
    transfer_frame: bool = True
    yaw: bool = True
    outline_frames: bool = True
    max_held_out_mm: float = 5.0

    def __post_init__(self) -> None:
        if not (isinstance(self.n_points, int) and self.n_points >= 10):
            raise InputError(f"n_points must be an int >= 10, got {self.n_points!r}")
        if not (self.n_relevant == "auto" or (isinstance(self.n_relevant, int) and self.n_relevant >= 1)):
            raise InputError(f"n_relevant must be an int >= 1 or 'auto', got {self.n_relevant!r}")
        if self.relevance_method not in ("auto", "rl", "exact"):
            raise InputError(f"relevance_method must be 'auto', 'rl' or 'exact', got {self.relevance_method!r}")
        if self.relevance_cost not in ("task", "path"):
            raise InputError(f"relevance_cost must be 'task' or 'path', got {self.relevance_cost!r}")
        if self.components not in ("held_out", "bic"):
            raise InputError(f"components must be 'held_out' or 'bic', got {self.components!r}")
        if self.hands not in ("auto", "off", "require"):
            raise InputError(f"hands must be 'auto', 'off' or 'require', got {self.hands!r}")
        if not (isinstance(self.auto_max, int) and self.auto_max >= 1):
            raise InputError(f"auto_max must be an int >= 1, got {self.auto_max!r}")
        if not (isinstance(self.smoothing_accel, (int, float)) and np.isfinite(self.smoothing_accel)
                and self.smoothing_accel >= 0):
            raise InputError(f"smoothing_accel must be a finite number >= 0 (m/s^2), got {self.smoothing_accel!r}")
        if not isinstance(self.transfer_frame, bool):
            raise InputError(f"transfer_frame must be true or false, got {self.transfer_frame!r}")
        if not isinstance(self.yaw, bool):
            raise InputError(f"yaw must be true or false, got {self.yaw!r}")
        if not (isinstance(self.max_held_out_mm, (int, float)) and np.isfinite(self.max_held_out_mm)
                and self.max_held_out_mm >= 0):
            raise InputError(f"max_held_out_mm must be a finite number >= 0 (mm), got {self.max_held_out_mm!r}")
        if not isinstance(self.outline_frames, bool):
            raise InputError(f"outline_frames must be true or false, got {self.outline_frames!r}")
        if self.relevance.n_relevant != RelevanceConfig().n_relevant:
            raise InputError(f"relevance.n_relevant = {self.relevance.n_relevant!r} is not read by the "
                             "teach flow: nbRelev is teach.n_relevant (or --relevant)")

    @classmethod
    def from_tables(cls, tables: dict) -> "TeachConfig":
        """The config of a TOML file's tables (``tplfd teach --config``).

        Parameters
        ----------
        tables : dict
            Tables vision, gmm, grouping, relevance, cut_in (each stage's fields) and teach (this
            class's own fields); absent ones keep their defaults.

        Returns
        -------
        TeachConfig

        Raises
        ------
        InputError
            Naming an unknown table or field, or a value out of range.
        """
        defaults = cls()
        stages = ("vision", "gmm", "grouping", "relevance", "cut_in")
        unknown = sorted(set(tables) - set(stages) - {"teach"})
        if unknown:
            raise InputError(f"unknown config table(s) {unknown}; known: {sorted(stages) + ['teach']}")
        parts = {name: config_files.build(getattr(defaults, name), tables.get(name), name) for name in stages}
        teach_table = dict(tables.get("teach", {}))
        clash = sorted(set(teach_table) & set(stages))
        if clash:
            raise InputError(f"[teach] cannot set {clash}: use their own tables")
        try:
            return cls(**parts, **teach_table)
        except TypeError as error:
            raise InputError(f"[teach]: {error}") from None

    def to_dict(self) -> dict:
        """The config as nested dicts (``tplfd config`` prints them as TOML).

        Returns
        -------
        dict
            One key per field, the stages' configs as dicts of their fields.
        """
        return dataclasses.asdict(self)

