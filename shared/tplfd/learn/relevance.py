"""Removing irrelevant frames (section 3.6, Algorithm 2), and an exact search to check it.

Reading of the paper implemented here (its text and its Algorithm 2 disagree):

- policy: probRelev starts at 1/P (eq. 11) and is kept normalised to sum 1;
- disturbance: Algorithm 2's, Delta = rand * (1 - probRelev), rand ~ U(0, 1) per frame (eq. 12's
  (rand - probRelev) * 0.05 is tiny next to the gaps that open between frames, so it stops exploring
  after the first update); lambda = (probRelev + Delta) / sum (eq. 13);
- action: the nbRelev frames of largest lambda reproduce a random demonstration m; the cost is
  eq. 14, the mean x-y distance to demonstration m;
- every iterPeriod iterations: the costs of all iterations so far are normalised to [0, 1]
  (Algorithm 2), the reward is r = sigmoid(-5 * cost) (eq. 15), and
      probRelev += sum_iter (r_iter - mean r) * lambda_iter * chosen_iter / iterPeriod,
  chosen_iter the 0/1 mask of the frames used in iteration iter and mean r the period's mean
  reward: Algorithm 2's update (probRelev + r * lambda / iterPeriod) restricted to the frames the
  reward is about, with the mean reward as a baseline so that a worse-than-usual choice lowers
  its frames. probRelev is then floored at 1e-6 and renormalised;
- output: the nbRelev frames of largest probRelev.
Why not the literal readings (they drag probRelev back towards uniform): docs/learning.md.
Seedable (``seed``); each iteration costs one reproduction of nbRelev frames, cheap because the
model's GMR on t is computed once per demonstration (TPGMM.condition).
"""

from __future__ import annotations

import itertools
import math

import numpy as np
from scipy.special import expit

from tplfd.errors import InputError
from tplfd.learn import checks
from tplfd.learn.config import RelevanceConfig
from tplfd.learn.em import Progress
from tplfd.learn.tpgmm import TPGMM

MAX_EXACT_COMBINATIONS = 5000
_PROB_FLOOR = 1e-6


def _check(model: TPGMM, data, A, b, n_relevant: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    data = checks.finite_array("data", data, ndim=3)
    n_demos = data.shape[0]
    if data.shape[2] != model.n_dims + 1:
        raise InputError(f"data must have 1+D = {model.n_dims + 1} columns, got shape {data.shape}")
    A, b = checks.frames(A, b, (n_demos, model.n_frames), model.n_dims + 1)
    if n_relevant > model.n_frames:
        raise InputError(f"n_relevant={n_relevant} is larger than the number of frames P={model.n_frames}")
    return data, A, b


def reproduction_cost(model: TPGMM, data: np.ndarray, A: np.ndarray, b: np.ndarray, m: int,
                      frames, mask: np.ndarray | None = None) -> float:
    """Eq. 14: mean x-y distance between demonstration m and its reproduction with ``frames``.

    Parameters
    ----------
    model, data, A, b
        As in :func:`select_relevant`.
    m : int
        The demonstration reproduced.
    frames : sequence of int
        The frames used, indices into P.
    mask : ndarray of bool, shape (M, T), or None
        The points where the path matters (at the parts, the gripper events). With a mask the
        cost is the mean of eq. 14 over every point and eq. 14 over the masked points; None or
        an empty row: eq. 14 alone.

    Returns
    -------
    float
        The cost, m.
    """
    frames = np.asarray(frames)
    mu, _ = model.reproduce(A[m, frames], b[m, frames], data[m, :, 0], frames=frames)
    distance = np.linalg.norm(mu[:, :2] - data[m, :, 1:3], axis=1)
    if mask is not None and mask[m].any():
        return float(0.5 * (distance.mean() + distance[mask[m]].mean()))
    return float(distance.mean())


def select_relevant(model: TPGMM, data, A, b, n_relevant: int = 2, seed: int | None = 0,
                    config: RelevanceConfig | None = None, progress: Progress | None = None,
                    mask: np.ndarray | None = None) -> np.ndarray:
    """Algorithm 2: the n_relevant frames whose reproductions fit the demonstrations best.

    Parameters
    ----------
    model : TPGMM
        Fitted over the P frames.
    data : ndarray, shape (M, T, 1+D)
        The demonstrations, time (s) in column 0.
    A : ndarray, shape (M, P, 1+D, 1+D)
        The frames' linear parts in each demonstration.
    b : ndarray, shape (M, P, 1+D)
        The frames' offsets in each demonstration.
    n_relevant, seed : int, int or None
        nbRelev and the seed of the random choices; ignored when ``config`` is given.
    config : RelevanceConfig or None
        All of Algorithm 2's settings; None: ``RelevanceConfig(n_relevant, seed=seed)``.
    progress : callable(step, total, message) or None
        Called after every update of the policy.
    mask : ndarray of bool, shape (M, T), or None
        The points where the path matters (see :func:`reproduction_cost`).

    Returns
    -------
    ndarray of int, shape (n_relevant,)
        Frame indices, most relevant first.

    Raises
    ------
    InputError
        If the arrays do not match the model or ``n_relevant`` > P.
    """
    config = config if config is not None else RelevanceConfig(n_relevant=n_relevant, seed=seed)
    data, A, b = _check(model, data, A, b, config.n_relevant)
    n_frames, n_demos = model.n_frames, data.shape[0]
    period, total = config.resolved(n_frames)
    rng = np.random.default_rng(config.seed)
    prob = np.full(n_frames, 1.0 / n_frames)                             # eq. 11
    costs = np.empty(total)
    weighted = np.zeros((period, n_frames))                              # lambda * chosen per iteration
    for it in range(total):
        lam = prob + rng.uniform(0.0, 1.0, n_frames) * (1.0 - prob)       # Algorithm 2, step 1
        lam /= lam.sum()                                                 # eq. 13
        chosen = np.argsort(-lam, kind="stable")[:config.n_relevant]
        m = int(rng.integers(n_demos))
        costs[it] = reproduction_cost(model, data, A, b, m, np.sort(chosen), mask)   # eq. 14
        weighted[it % period] = 0.0
        weighted[it % period, chosen] = lam[chosen]
        if (it + 1) % period == 0:                                       # Algorithm 2, step 2
            seen = costs[:it + 1]
            span = seen.max() - seen.min()
            norm = (costs[it + 1 - period:it + 1] - seen.min()) / span if span > 0 else np.zeros(period)
            reward = expit(-5.0 * norm)                                  # eq. 15
            prob = np.maximum(prob + (reward - reward.mean()) @ weighted / period, _PROB_FLOOR)
            prob /= prob.sum()
            if progress is not None:
                progress(it + 1, total, f"relevance: best frames {np.argsort(-prob)[:config.n_relevant].tolist()}")
    return np.argsort(-prob, kind="stable")[:config.n_relevant]


def select_relevant_exact(model: TPGMM, data, A, b, n_relevant: int = 2,
                          mask: np.ndarray | None = None) -> np.ndarray:
    """Score every combination of n_relevant frames on every demonstration; the best, sorted.

    The score is eq. 14 averaged over all M demonstrations: the reference that
    :func:`select_relevant` is checked against.

    Parameters
    ----------
    model, data, A, b
        As in :func:`select_relevant`.
    n_relevant : int
        Frames per combination.
    mask : ndarray of bool, shape (M, T), or None
        The points where the path matters (see :func:`reproduction_cost`).

    Returns
    -------
    ndarray of int, shape (n_relevant,)
        The best combination, ascending.

    Raises
    ------
    InputError
        If the arrays do not match the model, or there are more than
        ``MAX_EXACT_COMBINATIONS`` combinations.
    """
    data, A, b = _check(model, data, A, b, n_relevant)
    n_comb = math.comb(model.n_frames, n_relevant)
    if n_comb > MAX_EXACT_COMBINATIONS:
        raise InputError(f"C({model.n_frames}, {n_relevant}) = {n_comb} combinations are too many for "
                         f"the exact search (at most {MAX_EXACT_COMBINATIONS}); use select_relevant")
    combos = list(itertools.combinations(range(model.n_frames), n_relevant))
    scores = [np.mean([reproduction_cost(model, data, A, b, m, c, mask) for m in range(data.shape[0])])
              for c in combos]
    return np.array(combos[int(np.argmin(scores))])
