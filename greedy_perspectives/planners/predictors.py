"""Actor motion predictors for receding-horizon planning (:mod:`.receding`): one small interface.

A :data:`Predictor` is any callable ``predict(observed, steps) -> predicted``:

- ``observed``: ``(k + 1, n_actors, 3) float64`` the actors' true poses ``x, y, theta`` (m, m, rad)
  at steps ``0..k`` (the replan step ``k`` last); never anything later;
- ``steps``: how many future steps to predict (``1..W``, already clipped at the horizon);
- ``predicted``: ``(steps, n_actors, 3) float64`` poses for steps ``k+1 .. k+steps``, which the
  oracle then checks (:func:`~greedy_perspectives.scenario.check_actor_poses`: finite, on the map).

:data:`PREDICTORS` maps a name to a factory ``make(scenario, noise, seed) -> Predictor``:

- ``scripted``: the true future (the paper's setting: known actor trajectories);
- ``constant-velocity``: position and heading extrapolated from the last two observations
  (heading change wrapped into ``[-pi, pi)``); with one observation (``k = 0``) the actors stay;
- ``noisy``: the true future plus Gaussian position noise of standard deviation
  ``noise * sqrt(j)`` m at ``j`` steps ahead, drawn from ``numpy.random.default_rng(seed)`` made
  once per run, one ``(steps, n_actors, 2)`` draw per call, so a run is reproducible.

Predicted positions are clipped into the map box ``[0, nx g] x [0, ny g]`` (an extrapolation
may leave it; the oracle draws only actors on the map).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from ..scenario import Scenario

__all__ = ["Predictor", "PREDICTORS", "make_predictor", "scripted", "constant_velocity", "noisy"]

#: ``predict(observed (k+1, A, 3), steps) -> (steps, A, 3)``; see the module docstring.
Predictor = Callable[[np.ndarray, int], np.ndarray]


def _true_poses(scenario: Scenario) -> np.ndarray:
    return np.stack([a.trajectory for a in scenario.actors], axis=1).astype(np.float64)  # (T, A, 3)


def _clip(scenario: Scenario, poses: np.ndarray) -> np.ndarray:
    nx, ny = scenario.world.shape
    g = scenario.world.grid_size
    out = poses.copy()
    out[..., 0] = np.clip(out[..., 0], 0.0, nx * g)
    out[..., 1] = np.clip(out[..., 1], 0.0, ny * g)
    return out


def scripted(scenario: Scenario, noise: float = 0.0, seed: int = 0) -> Predictor:
    """The true future of the scenario's trajectories."""
    true = _true_poses(scenario)

    def predict(observed: np.ndarray, steps: int) -> np.ndarray:
        k = len(observed) - 1
        return true[k + 1:k + 1 + steps].copy()

    return predict


def constant_velocity(scenario: Scenario, noise: float = 0.0, seed: int = 0) -> Predictor:
    """Extrapolate each actor's last step (position and heading); stationary at ``k = 0``."""

    def predict(observed: np.ndarray, steps: int) -> np.ndarray:
        last = observed[-1]  # (A, 3)
        if len(observed) < 2:
            return np.repeat(last[None], steps, axis=0)
        v = last - observed[-2]
        v[:, 2] = (v[:, 2] + math.pi) % (2.0 * math.pi) - math.pi
        ahead = np.arange(1, steps + 1, dtype=np.float64)[:, None, None]
        return _clip(scenario, last[None] + ahead * v[None])

    return predict


def noisy(scenario: Scenario, noise: float = 0.5, seed: int = 0) -> Predictor:
    """The true future plus position noise ``N(0, (noise * sqrt(j))^2)`` at ``j`` steps ahead."""
    true = _true_poses(scenario)
    rng = np.random.default_rng(seed)

    def predict(observed: np.ndarray, steps: int) -> np.ndarray:
        k = len(observed) - 1
        out = true[k + 1:k + 1 + steps].copy()
        sd = noise * np.sqrt(np.arange(1, steps + 1, dtype=np.float64))[:, None, None]
        out[..., :2] += sd * rng.standard_normal((steps, out.shape[1], 2))
        return _clip(scenario, out)

    return predict


#: Predictor names accepted by ``--predictor``, each with its factory ``(scenario, noise, seed)``.
PREDICTORS: dict[str, Callable[[Scenario, float, int], Predictor]] = {
    "scripted": scripted,
    "constant-velocity": constant_velocity,
    "noisy": noisy,
}


def make_predictor(name: str, scenario: Scenario, noise: float = 0.5, seed: int = 0) -> Predictor:
    """The predictor ``name`` of :data:`PREDICTORS` for ``scenario``; ``ValueError`` otherwise."""
    make = PREDICTORS.get(name)
    if make is None:
        raise ValueError(f"unknown predictor {name!r}; expected one of {', '.join(PREDICTORS)}")
    return make(scenario, noise, seed)
