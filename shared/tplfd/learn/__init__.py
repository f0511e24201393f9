"""tplfd.learn: the learning core (pure numpy/scipy, no bus).

TP-GMM by EM with ring Gaussians for orientation-less frames, TP-GMR, grouping of redundant frames
(Algorithm 1), selection of relevant frames (Algorithm 2), the B-spline cut-in (section 3.8) and the
path metrics of Table 2.
"""

from tplfd.learn.config import CutInConfig, GMMConfig, GroupingConfig, RelevanceConfig
from tplfd.learn.em import FitReport
from tplfd.learn.frames import frames_from_poses
from tplfd.learn.tpgmm import TPGMM

__all__ = [
    "TPGMM", "FitReport", "frames_from_poses",
    "GMMConfig", "GroupingConfig", "RelevanceConfig", "CutInConfig",
]
