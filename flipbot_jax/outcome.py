"""What an attempt did, read from the simulated state (no analytic success formula)."""

from __future__ import annotations

from typing import Any

import numpy as np
from flax import struct

MODES = ("success", "none", "several", "dropped", "diverged")
SUCCESS, NONE, SEVERAL, DROPPED, DIVERGED = range(len(MODES))


@struct.dataclass
class Outcome:
    sheets_moved: Any   # int: sheets that left the stack and are held at the end of the attempt
    final_lift_m: Any   # (n_sheets,) rise of each dynamic sheet at the end
    peak_lift_m: Any    # (n_sheets,) rise at the end of the push, before the hold
    mode: Any           # int: index into MODES
    diverged: Any       # bool: non-finite or exploding state; never rewarded
    duration_s: Any     # robot time of the attempt (motion overhead + simulated interaction)

    @property
    def reward(self):
        return (self.mode == SUCCESS).astype(np.float32)


def classify(final_lift, peak_lift, close, diverged, threshold: float, xp=np):
    """(sheets_moved, mode) from the sheets' rise; close = 0 means the fingers stayed open."""
    lifted = final_lift > threshold
    moved = xp.where(diverged | (close < 0.5), 0, lifted.sum(-1))
    peaked = (peak_lift > threshold).any(-1)
    mode = xp.where(moved == 1, SUCCESS, xp.where(moved >= 2, SEVERAL,
                    xp.where(peaked & (close >= 0.5), DROPPED, NONE)))
    mode = xp.where(diverged, DIVERGED, mode)
    return moved, mode


def is_diverged(qpos, qvel, xp=np, max_speed: float = 50.0):
    """Non-finite or exploding state."""
    finite = xp.isfinite(qpos).all() & xp.isfinite(qvel).all()
    return ~finite | (xp.abs(xp.where(xp.isfinite(qvel), qvel, 0.0)).max() > max_speed)
