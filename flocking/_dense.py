"""The dense O(n^2) reference of the flocking model (private): every pair of agents, no neighbour search.

This is the one reference implementation that the tests compare the fast path with
(:func:`flocking.flocking_control` after neighbour selection) and that ``evaluation/flocking_scaling.py``
times side by side with :func:`flocking.simulate`. It is written straight from the formulas of
:func:`flocking.flocking_control`'s docstring (the report's §3.1.2-3.1.3) with the model's elementwise
building blocks (:func:`~flocking.sigma_norm`, :func:`~flocking.sigma_grad`, :func:`~flocking.bump`,
:func:`~flocking.phi`, :func:`~flocking.direction_coefficient`), which are tested against their closed
forms on their own; it shares nothing with the pair kernel of :mod:`flocking.model` (cache blocks,
coordinate columns, the series for the bump, mutual pairs) or with the neighbour search.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from .model import bump, direction_coefficient, phi, sigma_grad, sigma_norm
from .params import Direction, Params
from .state import State

__all__ = [
    "dense_control",
    "dense_step",
]

FloatArray = NDArray[np.float64]


def dense_control(
    positions: FloatArray, velocities: FloatArray, targets: FloatArray, /, *, params: Params, block: int = 256
) -> FloatArray:
    """The control input ``u_i`` of every agent, from every pair of agents.

    For agent ``i`` with neighbours ``N_i = {j != i : ||q_j - q_i|| < r}``::

        u_i = s_i sum_j c_ij phi_alpha(z_ij) n_ij + sum_j c_d a_ij (p_j - p_i) - c1 (q_i - q_goal_i) - c2 p_i

    with ``z_ij = ||q_j - q_i||_sigma``, ``a_ij = rho_h(z_ij / r_alpha)``, ``phi_alpha(z) = a_ij phi(z -
    d_alpha)``, ``n_ij = sigma_eps(q_j - q_i)``, ``c_d`` the direction coefficient of the goal direction
    ``q_goal_i - q_i`` and the neighbour's velocity (``"heading"``) or bearing (``"bearing"``), or 1
    (``"none"``), ``c_ij = 1`` where ``z_ij < d_alpha`` and ``c_d`` elsewhere, and ``s_i = 1 / card(N_i)``
    when ``params.normalise`` (1 otherwise, or without neighbours).

    Parameters
    ----------
    positions, velocities, targets : (n, dim) ndarray
        The agents' positions, velocities and current goals.
    params : Params, keyword-only
        Model parameters (``precision`` is ignored: this is always double precision).
    block : int, keyword-only
        Agents per block of rows: memory O(block n dim).

    Returns
    -------
    (n, dim) ndarray
        The control inputs.

    Time complexity: O(n^2 dim).
    """
    assert params.r is not None
    q, p, g = (np.asarray(x, dtype=np.float64) for x in (positions, velocities, targets))
    n = len(q)
    u = np.zeros_like(q)
    for lo in range(0, n, block):
        hi = min(lo + block, n)
        dq = q[None, :, :] - q[lo:hi, None, :]  # (b, n, dim): q_j - q_i
        dp = p[None, :, :] - p[lo:hi, None, :]
        near = np.sqrt(np.einsum("ijk,ijk->ij", dq, dq)) < params.r
        near[np.arange(hi - lo), np.arange(lo, hi)] = False  # not its own neighbour
        z = sigma_norm(dq, eps=params.eps)
        a_ij = bump(z / params.r_alpha, h=params.h) * near
        action = a_ij * phi(z - params.d_alpha, a=params.a, b=params.b)
        goal_dir = np.broadcast_to((g - q)[lo:hi, None, :], dq.shape)
        if params.direction is Direction.HEADING:
            c_d = direction_coefficient(goal_dir, np.broadcast_to(p[None, :, :], dq.shape))
        elif params.direction is Direction.BEARING:
            c_d = direction_coefficient(goal_dir, dq)
        else:
            c_d = np.ones(z.shape)
        c_ij = np.where(z < params.d_alpha, 1.0, c_d)
        gradient = np.einsum("ij,ijk->ik", c_ij * action, sigma_grad(dq, eps=params.eps))
        if params.normalise:
            gradient /= np.maximum(near.sum(axis=1), 1)[:, None]
        u[lo:hi] = gradient + np.einsum("ij,ijk->ik", c_d * a_ij, dp)
    return u - params.c1 * (q - g) - params.c2 * p


def dense_step(state: State, params: Params, /, *, block: int = 256) -> State:
    """One step of the model with :func:`dense_control` and ideal actuators (``v <- v + u dt``,
    ``q <- q + v dt``); arrivals are not removed.

    Parameters
    ----------
    state : State
        The agents.
    params : Params
        Model parameters and ``dt``.
    block : int, keyword-only
        As for :func:`dense_control`.

    Returns
    -------
    State
        The agents one step later.

    Time complexity: O(n^2 dim).
    """
    u = dense_control(state.positions, state.velocities, state.goals, params=params, block=block)
    v = state.velocities + params.dt * u
    return State(state.positions + params.dt * v, v, state.goals, state.ids, state.time + params.dt)
