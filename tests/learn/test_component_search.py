"""Choosing K: the coarse grid, and the search that finds a single minimum with few scores."""

from __future__ import annotations

import pytest

from tplfd.errors import InputError
from tplfd.learn.component_search import coarse_grid, search_minimum


def test_coarse_grid_of_the_pipelines_range():
    assert coarse_grid(4, 40) == [40, 29, 21, 15, 11, 8, 6, 4]


@pytest.mark.parametrize("lo, hi", [(1, 1), (1, 6), (2, 8), (4, 40), (3, 100)])
def test_coarse_grid_spans_the_range_in_bounded_steps(lo, hi):
    grid = coarse_grid(lo, hi)
    assert grid[0] == hi and grid[-1] == lo
    assert all(upper > lower for upper, lower in zip(grid, grid[1:]))
    assert all(upper / lower <= 1.4 + 1 / lower for upper, lower in zip(grid, grid[1:]))


class CountingScore:
    """A score with one minimum at ``k0`` (steeper on one side), counting its calls."""

    def __init__(self, k0, left=1.0, right=3.0, feasible_up_to=None):
        self.k0, self.left, self.right, self.feasible_up_to = k0, left, right, feasible_up_to
        self.calls = []

    def __call__(self, k):
        self.calls.append(k)
        if self.feasible_up_to is not None and k > self.feasible_up_to:
            return None
        return (self.k0 - k) * self.left if k < self.k0 else (k - self.k0) * self.right


@pytest.mark.parametrize("left, right", [(1.0, 3.0), (5.0, 0.2)])
def test_finds_every_single_minimum_in_the_range_with_few_scores(left, right):
    for k0 in range(4, 41):
        score = CountingScore(k0, left, right)
        best, scores = search_minimum(score, 4, 40)
        assert best == k0
        assert len(score.calls) == len(set(score.calls)) == len(scores)   # no K scored twice
        assert len(scores) <= 11                                          # of 37 in the range
        assert all(k in scores for k in (k0 - 1, k0 + 1) if 4 <= k <= 40)  # the minimum is bracketed


def test_a_minimum_at_either_end_of_the_range():
    assert search_minimum(CountingScore(40), 4, 40)[0] == 40
    assert search_minimum(CountingScore(1), 4, 40)[0] == 4
    assert search_minimum(CountingScore(5), 5, 5) == (5, {5: 0.0})


def test_the_search_is_deterministic():
    first, second = CountingScore(17), CountingScore(17)
    search_minimum(first, 4, 40)
    search_minimum(second, 4, 40)
    assert first.calls == second.calls


def test_k_that_cannot_be_fitted_are_skipped_and_left_out():
    score = CountingScore(40, feasible_up_to=25)          # the score falls up to 40, but K > 25 fails
    best, scores = search_minimum(score, 4, 40)
    assert best == 25
    assert max(scores) == 25 and 29 in score.calls


def test_bad_input_is_named():
    with pytest.raises(InputError, match="no K in \\[4, 40\\]"):
        search_minimum(lambda k: None, 4, 40)
    with pytest.raises(InputError, match="patience"):
        search_minimum(CountingScore(5), 4, 40, patience=0)
    with pytest.raises(InputError, match="lo=5, hi=4"):
        coarse_grid(5, 4)
    with pytest.raises(InputError, match="ratio"):
        coarse_grid(4, 40, ratio=1.0)
