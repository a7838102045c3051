"""Gripper motion of one attempt as actuator targets, written once for NumPy and jax.numpy.

Actuator targets are the wrist joints: x (m, along the sheet, 0 = free edge), z (m, height of
the pad centre above the table), pitch (rad, positive tips the pad's spine-side edge down).
The controls keep the dtype of the pose they start from: float32 for MJX, float64 for C MuJoCo.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from flipbot_jax import config_io
from flipbot_jax.physics.numerics import const


@dataclasses.dataclass(frozen=True)
class MotionConfig:
    """Phase lengths (physics steps) and distances (m) of the swipe and the attempt."""

    hover_height_m: float = 0.06
    edge_inset_m: float = 0.0          # attempt: pad centre this far inside the free edge
    swipe_inset_m: float = 0.008       # swipe: pad centre this far inside the edge, on the top sheet
    settle_steps: int = 150            # sheets settle on the stack, gripper hovering
    descend_steps: int = 100           # down to the estimated surface + tolerance
    tolerance_m: float = 0.001         # clearance above the estimated surface
    inflate_steps: int = 80            # pressurised finger presses into the stack
    swipe_press_m: float = 0.0015      # how far the inflated finger presses below contact
    rub_steps: int = 60                # the swipe: a short rub towards the spine
    rub_m: float = 0.003
    sense_steps: int = 40              # hold, then read the F/T sensor
    # the F/T is the mean of the last readings of the hold, zeroed first by the mean of as
    # many free-air readings at the end of the hover, as a controller biases its sensor
    ft_average_steps: int = 30
    move_steps: int = 80               # to the pose chosen by the action
    flex_steps: int = 200              # push towards the spine: the sheet buckles
    flex_m: float = 0.03
    hold_steps: int = 80               # close the fingers and hold, then count
    drag_threshold_m: float = 0.008    # a sheet dragged this far with the finger is separated

    def __post_init__(self):
        names = [f.name for f in dataclasses.fields(self)]
        config_io.check_positive_ints(self, "motion", [n for n in names if n.endswith("_steps")])
        for name in names:
            v = getattr(self, name)
            if not name.endswith("_steps") and (isinstance(v, bool) or not isinstance(
                    v, (int, float)) or not np.isfinite(v)):
                raise ValueError(f"motion field '{name}' must be a finite number, got {v!r}")
        if self.ft_average_steps > self.sense_steps:
            raise ValueError("motion field 'ft_average_steps' must not exceed 'sense_steps'")
        if self.ft_average_steps > self.settle_steps:
            raise ValueError("motion field 'ft_average_steps' must not exceed 'settle_steps' "
                             "(the tare averages the end of the hover)")

    @property
    def swipe_steps(self) -> int:
        return self.descend_steps + self.inflate_steps + self.rub_steps + self.sense_steps

    def ft_window(self) -> tuple[int, int]:
        """[start, stop) of the swipe's physics steps whose F/T readings are averaged."""
        return self.swipe_steps - self.ft_average_steps, self.swipe_steps

    def tare_window(self) -> tuple[int, int]:
        """[start, stop) of the settle's physics steps whose free-air F/T readings the tare
        averages: the end of the hover (all of it if the hover is shorter)."""
        return max(0, self.settle_steps - self.ft_average_steps), self.settle_steps

    @property
    def act_steps(self) -> int:
        return self.move_steps + self.flex_steps + self.hold_steps

    @property
    def attempt_steps(self) -> int:
        return self.settle_steps + self.swipe_steps + self.act_steps


# Phases a few times shorter than the defaults (50 swipe steps, 40 attempt steps): for checks
# of shapes, compilation and engine agreement (the environment's tests, bench/compile_time.py).
# Too short for the attempt's physics to mean much.
SHORT_MOTION = MotionConfig(settle_steps=20, descend_steps=20, inflate_steps=10, rub_steps=10,
                            sense_steps=10, ft_average_steps=5, move_steps=10, flex_steps=20,
                            hold_steps=10)


def _ramp(start, end, n: int, xp):
    """(n, 3) targets moving linearly (smoothstep in time) from start to end."""
    s = (np.arange(1, n + 1) / n).astype(np.float64)
    s = 3 * s**2 - 2 * s**3
    s = const(s, start.dtype, xp)[:, None]
    return start[None, :] * (1 - s) + end[None, :] * s


def hover_pose(cfg: MotionConfig, xp=np, dtype=None):
    """(3,) wrist targets hovering over the stack, in `dtype` (default: xp's float)."""
    dtype = xp.zeros(()).dtype if dtype is None else dtype
    return const([-cfg.edge_inset_m, cfg.hover_height_m, 0.0], dtype, xp)


def settle_controls(cfg: MotionConfig, xp=np, dtype=None):
    """(settle_steps, 3): hover while the sheets settle."""
    return xp.broadcast_to(hover_pose(cfg, xp, dtype), (cfg.settle_steps, 3))


def swipe_controls(surface_z, pad_radius: float, offset, cfg: MotionConfig, xp=np):
    """(swipe_steps, 3) targets of the swipe, and the pose it ends at.

    surface_z: estimated height of the stack top from depth (m), whose dtype the controls keep;
    offset: (2,) calibration error.
    """
    dtype = xp.asarray(surface_z).dtype
    c = lambda v: const(v, dtype, xp)
    offset = xp.asarray(offset, dtype=dtype)
    hover = hover_pose(cfg, xp, dtype)
    x0 = c(-cfg.swipe_inset_m) + offset[0]
    touch_z = surface_z + c(pad_radius) + c(cfg.tolerance_m) + offset[1]
    touch = xp.stack([x0, touch_z, 0.0 * touch_z])
    pressed = touch - c([0.0, cfg.tolerance_m + cfg.swipe_press_m, 0.0])
    rubbed = pressed - c([cfg.rub_m, 0.0, 0.0])
    parts = [
        _ramp(hover, touch, cfg.descend_steps, xp),
        _ramp(touch, pressed, cfg.inflate_steps, xp),
        _ramp(pressed, rubbed, cfg.rub_steps, xp),
        xp.broadcast_to(rubbed, (cfg.sense_steps, 3)),
    ]
    return xp.concatenate(parts, axis=0), rubbed


MAX_EXTRA_PRESS_M = 0.003   # a second press at most this much deeper than the swipe's


def check_extra_press(extra_press_m) -> None:
    """Refuse a second press that is not a number in (0, MAX_EXTRA_PRESS_M] m, naming it."""
    if isinstance(extra_press_m, bool) or not isinstance(extra_press_m, (int, float)) or not (
            0 < extra_press_m <= MAX_EXTRA_PRESS_M):
        raise ValueError(f"the extra press must be a number in (0, {MAX_EXTRA_PRESS_M}] m, got "
                         f"{extra_press_m!r}")


def deeper_touch(touch, extra_press_m: float, cfg: MotionConfig, xp=np):
    """The swipe's (swipe_steps, 3) targets `touch` pressing `extra_press_m` deeper: the same
    descent, the press phase ramped that much further down, rub and hold there. A second press
    at the same spot planned from the swipe's look (no new depth image), so the step in fz
    between the two presses is free of the depth camera's error."""
    check_extra_press(extra_press_m)
    deeper = dataclasses.replace(cfg, swipe_press_m=cfg.swipe_press_m + extra_press_m)
    zero = np.zeros(2)
    step = swipe_controls(0.0, 0.0, zero, deeper)[0] - swipe_controls(0.0, 0.0, zero, cfg)[0]
    return touch + const(step, xp.asarray(touch).dtype, xp)


def act_controls(swipe_end, action_values, cfg: MotionConfig, xp=np, world_z=None):
    """(act_steps, 3) targets of the attempt from the post-swipe pose.

    action_values: (4,) x (m, positive towards the free edge), z (m, positive away from the
    stack), theta (rad), close (0 or 1; the fingers' pinch does not change the pad path).
    world_z: where finite, the pad height (m) the action's z is measured from instead of the
    swipe's end (an open-loop controller's). The controls keep the dtype of `swipe_end`.
    """
    dtype = swipe_end.dtype
    action_values = xp.asarray(action_values, dtype=dtype)
    # x is measured from the attempt's nominal pose at the corner, z and theta from the swipe's end
    back_to_corner = const(cfg.swipe_inset_m + cfg.rub_m - cfg.edge_inset_m, dtype, xp)
    z_from = swipe_end[1] if world_z is None else xp.where(xp.isfinite(world_z), world_z,
                                                           swipe_end[1])
    target = xp.stack([swipe_end[0] + back_to_corner + action_values[0],
                       z_from + action_values[1], swipe_end[2] + action_values[2]])
    flexed = target - const([cfg.flex_m, 0.0, 0.0], dtype, xp)
    parts = [
        _ramp(swipe_end, target, cfg.move_steps, xp),
        _ramp(target, flexed, cfg.flex_steps, xp),
        xp.broadcast_to(flexed, (cfg.hold_steps, 3)),
    ]
    return xp.concatenate(parts, axis=0)


def whole_attempt_controls(surface_z, pad_radius: float, offset, action_values,
                           cfg: MotionConfig, xp=np):
    """(attempt_steps, 3): settle, swipe and act in one sequence, for a surface height known
    in advance (benchmarks step the same physics without the depth image in between)."""
    swipe, end = swipe_controls(surface_z, pad_radius, offset, cfg, xp)
    return xp.concatenate([settle_controls(cfg, xp, end.dtype), swipe,
                           act_controls(end, action_values, cfg, xp)])
