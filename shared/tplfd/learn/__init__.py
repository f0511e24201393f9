"""tplfd.learn: the learning core (pure numpy/scipy, no bus).

TP-GMM by EM with ring Gaussians for orientation-less frames, TP-GMR, grouping of redundant frames
(Algorithm 1), selection of relevant frames (Algorithm 2), the B-spline cut-in (section 3.8) and the
path metrics of Table 2. Arrays: time in column 0, then the task dimensions (x, y, z, g).
"""

from tplfd.learn.config import CutInConfig, GMMConfig, GroupingConfig, RelevanceConfig
from tplfd.learn.cutin import cut_in
from tplfd.learn.em import FitReport
from tplfd.learn.frames import frames_from_poses
from tplfd.learn.grouping import group_redundant, redundancy_ratios
from tplfd.learn.metrics import d_all, d_end, d_start
from tplfd.learn.relevance import reproduction_cost, select_relevant, select_relevant_exact
from tplfd.learn.tpgmm import TPGMM

__all__ = [
    "TPGMM", "FitReport", "frames_from_poses",
    "group_redundant", "redundancy_ratios",
    "select_relevant", "select_relevant_exact", "reproduction_cost",
    "cut_in", "d_all", "d_start", "d_end",
    "GMMConfig", "GroupingConfig", "RelevanceConfig", "CutInConfig",
]
