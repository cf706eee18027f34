"""Path following under control and sensing uncertainty (seed chapter 6, docs/following.md)."""

from __future__ import annotations

import math

from .base import RobotEnv

__all__ = ["PathFollowingEnv"]


class PathFollowingEnv(RobotEnv):
    r"""
    ## Description

    A differential-drive robot (a convex polygon, docs/definitions.md §Robot) follows the reference path of
    a scenario (seed chapter 6) to its end, in a workspace of line-segment walls, under
    multiplicative wheel-speed noise and bounded pose-sensing noise. The observation
    carries the path-following errors ``(y_e, theta_e)`` of (6.1) and the estimated
    linear control uncertainty field (LCUF, seed chapter 5) at the observed pose, so a
    policy can slow down and recover where the field is low, as Algorithm 6.2 does.

    Dynamics: each step holds the command ``(v, w)`` for the control period ``T`` (zero-order hold).
    Each wheel speed ``v_r, v_l = v +- w B / 2`` is multiplied by ``1 + U[-cu_robot, cu_robot]``
    (one draw per period, or per substep with ``noise_per_substep=True``) and the robot moves on the
    exact circular arc of the noisy speeds (:mod:`cuf_gym.envs.simulation`). **A collision is
    touching**: the robot polygon touches or overlaps a wall on the exact swept arc (Pymunk capsules
    at adaptive substeps as the broad phase, the exact test near the walls). The observed pose is
    the true pose plus ``U[-dx, dx] x U[-dy, dy] x U[-dtheta, dtheta]`` (``sensor_noise``).

    ## Action Space

    ``Box(-1, 1, (2,), float32)``. ``action_mode="vw"`` (default): the target is
    ``(v, w) = (a0 v_max, a1 w_max)`` [unit/s, rad/s]. ``action_mode="wheels"``: the
    target wheel speeds are ``(v_r, v_l) = (a0, a1) wheel_max`` (default ``wheel_max =
    v_max``), converted to ``(v, w)`` and clipped to ``|v| <= v_max``, ``|w| <= w_max``.
    The command then moves from the previous one by at most ``a_max T`` in ``v`` and
    ``alpha_max T`` in ``w`` (acceleration limits; 0.1 per step for Table 6.1).
    Out-of-range actions are clipped; NaN or inf raises ``ValueError``.
    :meth:`action_from_vw` gives the action that requests a ``(v, w)``.

    ## Observation Space

    A flat ``Box`` (float32) of the parts chosen by ``obs_mode``, in this order (or a
    ``Dict`` of the same parts with ``dict_obs=True``); with the default ``"full"`` and
    ``n_rays=0`` its shape is ``(23,)`` (``(19,)`` in ``-v0``, without 18-21). ``l_c`` is the
    robot's characteristic length, ``sq(x, c) = x / (|x| + c)`` (linear with slope ``1 / c``
    near 0, so an LCU of 0.2 reads 0.17 and 1 reads 0.5). Pose, path errors and LCU are those
    of the **observed** (noisy) pose. ``task.codec.decode`` (or :meth:`decode_observation`) inverts it.

    | Num   | Observation                                          | Unit   | Min | Max |
    |-------|------------------------------------------------------|--------|-----|-----|
    | 0     | ``x`` normalized by the workspace bounds             | -      | -1  | 1   |
    | 1     | ``y`` normalized by the workspace bounds             | -      | -1  | 1   |
    | 2     | ``cos theta``                                        | -      | -1  | 1   |
    | 3     | ``sin theta``                                        | -      | -1  | 1   |
    | 4     | ``v / v_max`` (current command)                      | -      | -1  | 1   |
    | 5     | ``w / w_max`` (current command)                      | -      | -1  | 1   |
    | 6     | ``sq(y_e, 2)``, lateral error                        | unit   | -1  | 1   |
    | 7     | ``theta_e / pi``, heading error                      | rad    | -1  | 1   |
    | 8     | ``sq(kappa_R l_c, 1)``, path curvature at R          | 1/unit | -1  | 1   |
    | 9     | ``s / length``, progress                             | -      | 0   | 1   |
    | 10    | direction of motion (+1 forward, -1 backward)        | -      | -1  | 1   |
    | 11    | ``sq(LCU forward, 1)``                               | -      | 0   | 1   |
    | 12    | ``sq(LCU backward, 1)``                              | -      | 0   | 1   |
    | 13    | ``sq(dLCU/dx, 1)`` (world frame)                     | 1/unit | -1  | 1   |
    | 14    | ``sq(dLCU/dy, 1)``                                   | 1/unit | -1  | 1   |
    | 15    | ``sq(maximum of LCU over heading, 1)``               | -      | 0   | 1   |
    | 16    | ``cos(theta_m - theta)`` (heading of that maximum)   | -      | -1  | 1   |
    | 17    | ``sin(theta_m - theta)``                             | -      | -1  | 1   |
    | 18-20 | ``sq(min LCU ahead, 1)`` over 2.5, 5, 10 s at v_max  | -      | 0   | 1   |
    | 21    | ``cu_robot``, the wheel-speed noise bound            | -      | 0   | 1   |
    | 22    | time left ``/ time_limit``                           | s      | 0   | 1   |
    | 23... | ``n_rays`` lidar ranges ``/ lidar_range``            | unit   | 0   | 1   |

    18-20 (part ``lcu_ahead``): the minimum of the estimated LCU in the direction of motion at
    the path's poses (heading ``theta_R``) from the sensed ``s`` to ``s + direction t v_max``,
    for ``t`` = 2.5, 5 and 10 s (computed along the path every ``v_max T`` at reset).

    ``obs_mode`` presets: ``"full"``; ``"no_lcu"`` drops the field's parts 11-20;
    ``"policy"``: velocity, path, ``lcu_robot`` (11-17 with the gradient in the robot frame:
    along the heading and to the left), ``lcu_ahead``, noise and time, without the map-frame
    pose 0-3 (its meaning changes from map to map: what a learned policy should see);
    ``"policy_no_lcu"``: velocity, path, noise and time. Or a tuple of part names from
    ``("pose", "velocity", "path", "lcu", "lcu_robot", "lcu_ahead", "noise", "time",
    "lidar")``. The policy presets' entries are bounded, so a policy needs no observation
    normalization. The projection on the path uses the
    previous ``s`` as a hint (window 5 unit), so ``s`` does not jump to a nearby branch
    of the path.

    ## Rewards

    ``reward = sum(weight * term)`` with the weights of :class:`RewardWeights`
    (defaults in brackets), terms from the **true** pose (each also in
    ``info["reward_<name>"]``):

    - ``progress`` [1]: ``direction * (s - s_prev) / (v_max T)``, +1 at full speed along the path;
    - ``time`` [0.25]: ``-1`` per period; on a collision also minus the periods left to
      the time limit;
    - ``lateral`` [0.1]: ``-|y_e|`` [unit];  ``heading`` [0.1]: ``-|theta_e| / pi``;
    - ``effort`` [0.01]: ``-((v / v_max)^2 + (w / w_max)^2) / 2``;
    - ``smoothness`` [0.05]: ``-((dv / (a_max T))^2 + (dw / (alpha_max T))^2) / 2``;
    - ``collision`` [1]: ``-length / (v_max T)`` (the progress of the whole path) on the
      colliding step;  ``success`` [10]: ``+1`` at the end.

    So a faster run to the end earns more (a period at full speed earns about 0.75), and
    a collision is worse than reaching the end at any speed and worse than standing still.

    ``info`` also has ``cost`` (1.0 on a collision or a near miss else 0.0, Safety-Gymnasium's
    convention), ``collision``, ``near_miss`` (no collision, but the robot came closer than
    ``safety_buffer`` to a wall this period), ``clearance`` (smallest exact distance to a wall
    [unit] over this period's substep poses within 0.2 unit, or the buffer if larger, of a wall;
    ``inf`` when none), ``success``, ``true_pose``, ``observed_pose``, ``command``, ``lcu_true``
    (estimated LCU at the true pose, in the episode's direction;
    ``lcu_true_forward``/``_backward``), ``s``, ``y_e``, ``theta_e`` (true), ``t`` [s] and
    ``n_substeps``.

    ## Starting State

    The scenario's ``start`` (``general``: ``(-25, 5, -0.02)``) with command ``(0, 0)``;
    with ``starts="random"``, a start drawn from the env's generator at every reset
    (:mod:`cuf_gym.envs.starts`: near the path, near the walls, backward runs, the named
    starts), so that automatic resets (SB3, vector envs) see many starts.
    ``reset(options=...)``: ``start`` = a pose ``(x, y, theta)`` or the name of a
    scenario start (``"sim1"``, ``"sim2"``, ``"sim3"`` in ``general``; ``"sim3"``
    drives backward), ``direction`` (+1/-1), ``command`` (initial ``(v, w)``). A start
    outside the workspace bounds, or touching or overlapping a wall, raises ``ValueError``
    (one within the safety buffer is allowed). ``scenario="random"`` draws a
    :func:`~cuf_gym.scenarios.random_corridor` (seed in ``[0, 2**31 - 1)``) from the
    reset's ``np_random`` (same seed, same corridor).

    ## Episode End

    Termination: a collision (the robot touches a wall; the pose stops at the first
    contact), or the end of the path reached (true ``s`` within
    ``tolerance.distance`` = 1.5 unit of the end in the direction of motion).
    Truncation: the time limit ``time_limit`` [s] (default ``4 length / v_max + 60``,
    288 s on ``general``), the only limit (the registration sets no
    ``max_episode_steps``). Stepping after the end without ``reset()`` raises
    ``RuntimeError``.

    ## Arguments

    ``scenario`` (name, JSON path, :class:`~cuf_gym.scenarios.Scenario` or ``"random"``; default
    ``"general"``), ``render_mode`` (``"rgb_array"``, ``"human"``), ``T`` [s] (0.5), ``action_mode``
    (``"vw"``, ``"wheels"``), ``wheel_max`` [unit/s], ``cu_robot`` (0.2), ``noise_per_substep``
    (False), ``sensor_noise`` (``(dx, dy, dtheta)`` [unit, unit, rad], ``(0.1, 0.1, 0.01)``),
    ``obs_mode`` (``"full"``), ``dict_obs`` (False), ``n_rays`` (0), ``lidar_range`` [unit] (30),
    ``safety_buffer`` [unit] (0.2: near-miss distance, a cost, not a collision), ``reward_weights``
    (:class:`RewardWeights`), ``tolerance`` (:class:`GoalTolerance`), ``time_limit`` [s] (> 0),
    ``lcu_V`` [unit/s] (1, nominal speed of the LCU field), ``starts`` (``"scenario"`` or
    ``"random"``), ``render_lcu`` (False: heat map of the maximum LCU over heading),
    ``obs_version`` (the presets' version, set by the registered id: 1, or 0 for ``-v0``),
    ``info_keys`` (``None``: every key above; or a sequence of them, the only ones ``info``
    then holds: a vector env merges every key of every env at every step, so a lean ``info``
    such as ``("success", "cost")`` keeps it near the speed of its envs; ``env.unwrapped.
    info_key_names()`` lists them).

    What a model-based agent may know (robot, map, path, ``T``, ``cu_robot``, noise
    bounds, safety buffer, time limit, codec, field) is ``env.unwrapped.task``
    (:class:`~cuf_gym.envs.task.Task`), set at every reset.

    >>> import gymnasium as gym
    >>> import cuf_gym
    >>> env = gym.make("cuf_gym/PathFollowing-v1", scenario="general", cu_robot=0.2)
    >>> obs, info = env.reset(seed=0, options={"start": "sim2"})
    >>> obs.shape
    (23,)
    >>> obs, reward, terminated, truncated, info = env.step(env.action_space.sample())

    ## Version History

    - v1: the presets gain the parts ``lcu_ahead`` (the field ahead on the path) and
      ``noise`` (``cu_robot``); ``"policy"`` sees the field's gradient in the robot frame
      (``lcu_robot``). Dynamics, rewards and ``info`` are those of v0; v0's presets stay
      available as ``PathFollowing-v0``.
    - v0: initial version (observations, rewards and the time limit as above). A collision is
      touching; before the ``safety_buffer`` argument the robot collided within 0.2 unit of a
      wall (that distance is now a near miss, a cost in ``info``).
    """

    TASK_PART = "path"

    def _is_success(self) -> bool:
        tol = self.tolerance.distance
        assert self._s is not None  # set at reset
        if self._direction > 0:
            return self._s >= self.scenario.path.length - tol
        return self._s <= tol

    def _episode_progress(self) -> float:
        return self.scenario.path.length / (self.robot.v_max * self.T)

    def _reward_terms(self, collided: bool, success: bool) -> dict[str, float]:
        assert self._s is not None  # set at reset
        terms = {
            "progress": self._direction * (self._s - self._s_prev) / (self.robot.v_max * self.T),
            "lateral": -abs(self._y_e),
            "heading": -abs(self._theta_e) / math.pi,
        }
        terms.update(self._common_terms(collided, success))
        return terms
