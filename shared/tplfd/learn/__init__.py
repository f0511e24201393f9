"""tplfd.learn: the learning core (pure numpy/scipy, no bus).

TP-GMM by EM with ring Gaussians for orientation-less frames, TP-GMR (with the Student-t fusion of
frames) and the smoothest path within its Gaussians, grouping of redundant frames (Algorithm 1), selection of relevant frames (Algorithm 2), the B-spline cut-in (section 3.8) and the
path metrics of Table 2. Arrays: time in column 0, then the task dimensions (x, y, z, g).

Example (the teach and reproduce flows on the synthetic pick-and-place)::

    import numpy as np
    from tplfd.learn import (TPGMM, cut_in, d_all, frames_from_poses, group_redundant,
                             select_relevant, smoothest_path)
    from tplfd.learn.synthetic import make_task

    task = make_task(n_demos=5, n_features=3, n_irrelevant=6, noise=0.0002, seed=0)
    labels, leads = group_redundant(task.pos, task.ang, task.conf)        # Algorithm 1
    A, b = frames_from_poses(task.pos[:, leads], task.ang[:, leads])      # (M, P, 5, 5), (M, P, 5)
    model = TPGMM(n_components="auto").fit(task.data, A, b)              # EM, K by BIC
    relevant = select_relevant(model, task.data, A, b, seed=0)            # Algorithm 2
    mu, sigma = model.reproduce(A[0, relevant], b[0, relevant], task.data[0, :, 0], frames=relevant)
    mu = smoothest_path(mu, sigma, task.data[0, :, 0], accel_scale=0.5)  # within the Gaussians
    grasp = int(np.argmax(mu[:, 3] > 0.5))                                # first gripper event
    path = cut_in(np.column_stack([task.data[0, :, 0], mu]), start=np.array([0.4, 0.0, 0.3]),
                  latest=grasp)
    print(model.n_components, relevant, d_all(mu[:, :3], task.data[0, :, 1:4]), path.shape)
"""

from tplfd.lazy import lazy_exports

# The public names by the module that defines them, imported on first use (tplfd.lazy).
EXPORTS = {
    "tplfd.learn.tpgmm": ("TPGMM",),
    "tplfd.learn.em": ("FitReport",),
    "tplfd.learn.frames": ("frames_from_poses",),
    "tplfd.learn.grouping": ("group_redundant", "redundancy_ratios"),
    "tplfd.learn.relevance": ("select_relevant", "select_relevant_exact", "reproduction_cost"),
    "tplfd.learn.smoothing": ("smoothest_path",),
    "tplfd.learn.cutin": ("cut_in",),
    "tplfd.learn.metrics": ("d_all", "d_start", "d_end"),
    "tplfd.learn.config": ("GMMConfig", "GroupingConfig", "RelevanceConfig", "CutInConfig"),
}
__all__ = [name for names in EXPORTS.values() for name in names]
__getattr__, __dir__ = lazy_exports(__name__, EXPORTS)
