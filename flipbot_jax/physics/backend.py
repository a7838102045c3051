"""The physics backend interface: the few operations the swipe, the attempt and the outcome need.

A backend builds the scene's model from traced scene parameters, gives the state of the stack
at rest with the gripper hovering, rolls out (T, 3) wrist targets (averaging the F/T readings
of a window and reading the sheets' drag at chosen steps), ray casts the depth crop and says
whether a state diverged. Everything is a function of explicit arguments that works under
`jit` and `vmap`: the stages (`flipbot_jax/env/swipe.py`, `attempt.py`) are written once
against it and run unchanged on MJX's JAX pipeline, MuJoCo Warp and C MuJoCo.

`make_physics(cfg)` picks the backend that `SimConfig.backend` names.
"""

from __future__ import annotations

from typing import Any, Callable, NamedTuple, Protocol

import jax
import numpy as np

from flipbot_jax.physics.config import SimConfig
from flipbot_jax.physics.scene import SceneMapper, SceneParams


class Rollout(NamedTuple):
    """What `Physics.rollout` returns."""

    data: Any       # the backend's physics state after the last step
    ft: jax.Array   # (6,) mean F/T (N, N*m, sensor frame) over the window, or (T, 6) every step's
    drag: jax.Array  # (S, K) each sheet's drag towards the spine (m) after the asked steps,
                     # or (T, K) after every step


class Look(NamedTuple):
    """The swipe's look at the settled stack: its depth crop and the touch planned from it."""

    depth: jax.Array     # (res, res) z-depth (m) as the camera reports it
    touch: jax.Array     # (swipe_steps, 3) wrist targets of the touch, rub and sense
    end_pose: jax.Array  # (3,) the wrist targets the touch ends at


class Physics(Protocol):
    """One environment's physics; callers vmap and jit."""

    cfg: SimConfig
    mapper: SceneMapper
    float_dtype: Any     # the dtype of the backend's states, depth and controls

    def scene_model(self, p: SceneParams) -> Any:
        """The model of scene `p` (a pytree of traced arrays)."""

    def initial_data(self, m: Any, p: SceneParams) -> Any:
        """The stack at rest as the scene lays it out, the gripper hovering."""

    def rollout(self, m: Any, d: Any, ctrls: jax.Array, ft_window: tuple[int, int] | None = None,
                drag_steps: tuple[int, ...] | None = None) -> Rollout:
        """Step through (T, 3) wrist targets from `d`, the first of them at the first step."""

    def depth_image(self, m: Any, d: Any) -> jax.Array:
        """(res, res) z-depth (m) of the camera's crop in state `d`."""

    def diverged(self, d: Any) -> jax.Array:
        """Whether state `d` is non-finite or exploding."""

    def settle_look_touch(self, m: Any, d: Any, settle: jax.Array, look: Callable[[Any], Look],
                          tare_window: tuple[int, int], ft_window: tuple[int, int]):
        """Settle through `settle`, look at the settled state, touch along the look's plan:
        (final data, the look, mean F/T of the settle's tare window, of the touch's window)."""


def is_diverged(qpos, qvel, xp=np, max_speed: float = 50.0):
    """Non-finite or exploding state."""
    finite = xp.isfinite(qpos).all() & xp.isfinite(qvel).all()
    return ~finite | (xp.abs(xp.where(xp.isfinite(qvel), qvel, 0.0)).max() > max_speed)


def check_window(window: tuple[int, int] | None, n: int) -> None:
    """Refuse an F/T window outside a rollout's `n` steps, naming it."""
    if window is not None and not 0 <= window[0] < window[1] <= n:
        raise ValueError(f"rollout ft_window must be [start, stop) within its {n} steps, "
                         f"got {window}")


def two_rollouts(physics: Physics, m, d, settle, look, tare_window, ft_window):
    """`Physics.settle_look_touch` as the settle's rollout, the look, the touch's rollout."""
    settled = physics.rollout(m, d, settle, ft_window=tare_window, drag_steps=())
    seen = look(settled.data)
    touched = physics.rollout(m, settled.data, seen.touch, ft_window=ft_window, drag_steps=())
    return touched.data, seen, settled.ft, touched.ft


def make_physics(cfg: SimConfig) -> Physics:
    """The backend `cfg.backend` names."""
    if cfg.backend == "c":
        from flipbot_jax.physics.c_backend import CPhysics

        return CPhysics(cfg)
    from flipbot_jax.physics.mjx_backend import MjxPhysics

    return MjxPhysics(cfg)
