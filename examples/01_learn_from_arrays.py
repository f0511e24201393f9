"""Learn from arrays: TP-GMM on a synthetic pick-and-place, then TP-GMR in a new pair of frame poses.

    python examples/01_learn_from_arrays.py [--demos 5] [--seed 0]

No images, no bus: five demonstrations given as arrays (M, T, 5) with the poses of the frames that
carry them (Algorithm 1 picks the lead frames, the relevant ones are known here), the model fitted by
EM (K by BIC), the path of a held-out demonstration reproduced from its frames alone (eqs. 17-24).
"""

import argparse

import numpy as np

from tplfd.learn import TPGMM, d_all, frames_from_poses, group_redundant
from tplfd.learn.synthetic import make_task


def main(argv=None) -> float:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--demos", type=int, default=5)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)

    task = make_task(n_demos=args.demos + 1, n_features=3, n_irrelevant=0, noise=0.0002, seed=args.seed)
    _, leads = group_redundant(task.pos, task.ang, task.conf)               # Algorithm 1: one frame per part
    A, b = frames_from_poses(task.pos[:, leads], task.ang[:, leads])         # (M, P, 5, 5), (M, P, 5)
    model = TPGMM(n_components="auto").fit(task.data[:-1], A[:-1], b[:-1])   # the first M - 1 demonstrations
    t = task.data[-1, :, 0]
    mu, _ = model.reproduce(A[-1], b[-1], t)                                  # the last one's frames only
    error = d_all(mu[:, :3], task.data[-1, :, 1:4])
    print(f"{len(leads)} frames, K = {model.n_components}: held-out demonstration reproduced, "
          f"mean error {error * 1000:.1f} mm")
    return error


if __name__ == "__main__":
    main()
