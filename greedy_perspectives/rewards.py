"""The reward maths on top of per-face pixel densities: the only place it is written.

All densities are px/m^2 (see :class:`greedy_perspectives.oracle.DensityOracle`); every function
computes in float64 and is deterministic (fixed summation order, no tolerances).

- :func:`view_reward`: paper eq. (view_reward), ``R_v = sum_f sqrt(sum_i d_i(f))`` over the faces
  ``f`` of all actors and the robots ``i`` of a team;
- :func:`marginal_gain`: the gain of a view on top of prior coverage ``p``,
  ``sum_f sqrt(p_f + d_f) - sqrt(p_f)`` (paper eq. sequential);
- :func:`score_views`: a set of views at various time steps scored together (coverage per step,
  reward, gains): what the service's ``view-reward`` route answers;
- :func:`best_joint`: the joint choice of one option per group maximising ``R_v`` (the formation
  baseline's orientation search; tie-break: the first maximum in lexicographic order);
- :func:`mean_view_reward` / :func:`per_robot_view_reward`: the averages the reproduction
  tabulates (paper Table "results"; ``authors-code`` averaging divides by ``H + 1``,
  REFERENCE.md "Published results").

The reward is monotone and submodular in the set of views (``tests/test_rewards.py``).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

__all__ = ["view_reward", "marginal_gain", "ViewScore", "score_views", "best_joint", "EXHAUSTIVE_LIMIT",
           "AVERAGING_MODES", "mean_view_reward", "per_robot_view_reward"]

#: :func:`best_joint` searches every joint choice up to this many combinations, else it runs
#: coordinate ascent (the formation's 8 orientations and up to 7 actors stay exhaustive).
EXHAUSTIVE_LIMIT = 1 << 21
#: ``paper``: the mean over the ``H`` steps; ``authors-code``: the sum over ``H + 1``.
AVERAGING_MODES = ("paper", "authors-code")
_BATCH = 8192  # joint choices scored per numpy batch in best_joint


def view_reward(densities: ArrayLike) -> np.ndarray | float:
    """Paper eq. (view_reward) summed over faces: ``sum_f sqrt(sum_i densities[..., i, f])``.

    ``densities``: ``(..., n_robots, n_faces)``; returns ``(...)`` float64 (a float for 2-D input).
    """
    d = np.asarray(densities, dtype=np.float64)
    r = np.sqrt(d.sum(axis=-2)).sum(axis=-1)
    return float(r) if np.ndim(r) == 0 else r


def marginal_gain(densities: ArrayLike, prior: ArrayLike) -> np.ndarray:
    """``(n,) float64`` gain of each view ``densities (n, n_faces)`` on top of ``prior (n_faces,)``
    (or ``(n, n_faces)``, one prior per view): ``sum_f sqrt(prior_f + d_f) - sqrt(prior_f)``
    (paper eq. sequential)."""
    d = np.asarray(densities, dtype=np.float64)
    p = np.asarray(prior, dtype=np.float64)
    return (np.sqrt(p + d) - np.sqrt(p)).sum(axis=-1)


@dataclass(frozen=True)
class ViewScore:
    """A set of views scored together (:func:`score_views`); all float64.

    ``coverage (T, F)``: the sum of the views' densities at each step; ``step_rewards (T,)``:
    ``sum_f sqrt(coverage)``; ``step_gains (T,)``: ``sum_f sqrt(prior + coverage) - sqrt(prior)``;
    ``view_gains (n,)``: each view's own gain on top of the prior at its step.
    """

    coverage: np.ndarray
    step_rewards: np.ndarray
    step_gains: np.ndarray
    view_gains: np.ndarray

    @property
    def reward(self) -> float:
        """``sum_t step_rewards``: the view reward of the set (paper eq. view_reward over steps)."""
        return float(self.step_rewards.sum())

    @property
    def marginal_gain(self) -> float:
        """``sum_t step_gains``: the set's gain on top of the prior (paper eq. sequential)."""
        return float(self.step_gains.sum())


def score_views(densities: ArrayLike, steps: ArrayLike, horizon: int, prior: ArrayLike | None = None) -> ViewScore:
    """Score views ``densities (n, F)`` px/m^2 taken at time steps ``steps (n,)`` int in
    ``0..horizon-1``, on top of ``prior (horizon, F)`` px/m^2 (default zero coverage)."""
    d = np.asarray(densities, dtype=np.float64)
    steps = np.asarray(steps, dtype=np.int64)
    if d.ndim != 2 or steps.shape != (len(d),):
        raise ValueError(f"densities must be (n, n_faces) and steps (n,); got {d.shape} and {steps.shape}")
    n_faces = d.shape[1]
    p = np.zeros((horizon, n_faces)) if prior is None else np.asarray(prior, dtype=np.float64)
    if p.shape != (horizon, n_faces):
        raise ValueError(f"prior must be ({horizon}, {n_faces}) (time steps, faces), got {p.shape}")
    coverage = np.zeros((horizon, n_faces))
    np.add.at(coverage, steps, d)
    root_prior = np.sqrt(p)
    return ViewScore(coverage=coverage,
                     step_rewards=np.sqrt(coverage).sum(axis=1),
                     step_gains=(np.sqrt(p + coverage) - root_prior).sum(axis=1),
                     view_gains=(np.sqrt(p[steps] + d) - root_prior[steps]).sum(axis=1))


def best_joint(group_dens: ArrayLike, limit: int = EXHAUSTIVE_LIMIT) -> tuple[tuple[int, ...], float]:
    """One option per group maximising ``sum_f sqrt(sum_a D[a, o_a, f])``; ``D (A, O, F)`` float64
    px/m^2 (group ``a``'s summed densities under option ``o``). Returns ``(choice, value)``.

    Up to ``limit`` joint choices (``O ** A``): every one, the first maximum in lexicographic
    order of ``(o_0, o_1, ...)`` winning. Beyond: coordinate ascent from all zeros, groups in
    index order, each moving to its first best option only if strictly better, until stable.
    """
    D = np.asarray(group_dens, dtype=np.float64)
    A, n_opts, _ = D.shape
    if n_opts ** A > limit:
        return _coordinate_ascent(D)
    best: tuple[int, ...] = (0,) * A
    best_val = -np.inf
    combos = np.array(list(itertools.product(range(n_opts), repeat=A)), dtype=np.int64)  # lexicographic
    for s in range(0, len(combos), _BATCH):
        c = combos[s:s + _BATCH]  # (c, A)
        vals = np.sqrt(D[np.arange(A)[None, :], c].sum(axis=1)).sum(axis=1)
        k = int(np.argmax(vals))
        if vals[k] > best_val:  # strictly greater: the earlier batch keeps ties
            best, best_val = tuple(int(v) for v in c[k]), float(vals[k])
    return best, best_val


def _coordinate_ascent(D: np.ndarray) -> tuple[tuple[int, ...], float]:
    A = len(D)
    choice = [0] * A
    while True:
        changed = False
        for a in range(A):
            rest = D[np.arange(A), choice].sum(axis=0) - D[a, choice[a]]
            vals = np.sqrt(rest[None, :] + D[a]).sum(axis=1)
            k = int(np.argmax(vals))
            if vals[k] > vals[choice[a]]:
                choice[a], changed = k, True
        if not changed:
            return tuple(choice), float(np.sqrt(D[np.arange(A), choice].sum(axis=0)).sum())


def mean_view_reward(step_rewards: ArrayLike, averaging: str = "paper") -> float:
    """Mean over the ``H`` steps of ``R_v(t)`` (``step_rewards (H,)``); ``averaging="authors-code"``:
    the sum divided by ``H + 1`` (the authors' scripts average a CSV column whose last row is empty)."""
    if averaging not in AVERAGING_MODES:
        raise ValueError(f"averaging must be 'paper' or 'authors-code', got {averaging!r}")
    rv = np.asarray(step_rewards, dtype=np.float64)
    return float(rv.sum() / (len(rv) + 1)) if averaging == "authors-code" else float(rv.mean())


def per_robot_view_reward(step_rewards: ArrayLike, robots_counted: int, averaging: str = "paper") -> float:
    """:func:`mean_view_reward` divided by ``robots_counted`` (the scenario's number of robots, even
    for a formation that flies more: paper Table "results")."""
    return mean_view_reward(step_rewards, averaging) / robots_counted
