"""What an attempt did, read from the simulated state (no analytic success formula)."""

from __future__ import annotations

from typing import Any

import numpy as np
from flax import struct

from flipbot_jax.physics.numerics import const

MODES = ("success", "none", "several", "dropped", "diverged")
SUCCESS, NONE, SEVERAL, DROPPED, DIVERGED = range(len(MODES))


@struct.dataclass
class Outcome:
    sheets_moved: Any   # int: sheets separated from the stack and held at the end of the attempt
    final_drag_m: Any   # (n_sheets,) how far each sheet's outer end was dragged, at the end
    push_drag_m: Any    # (n_sheets,) the same at the end of the push, before the hold
    mode: Any           # int: index into MODES
    diverged: Any       # bool: non-finite or exploding state; never rewarded
    duration_s: Any     # robot time of the attempt (motion overhead + simulated interaction)

    @property
    def reward(self):
        return (self.mode == SUCCESS).astype(np.float32)


def classify(final_drag, push_drag, close, diverged, threshold: float, xp=np):
    """(sheets_moved, mode) from how far each sheet was dragged with the finger.

    A sheet whose outer end followed the finger towards the spine by more than `threshold` has
    been separated from the stack (buckled up, as the stack below blocks it) and lies between
    the closing fingers. close = 0 means the fingers stayed open: nothing is taken.
    """
    threshold = const(threshold, xp.asarray(final_drag).dtype, xp)
    taken = final_drag > threshold
    moved = xp.where(diverged | (close < 0.5), 0, taken.sum(-1))
    peaked = (push_drag > threshold).any(-1)
    mode = xp.where(moved == 1, SUCCESS, xp.where(moved >= 2, SEVERAL,
                    xp.where(peaked & (close >= 0.5), DROPPED, NONE)))
    mode = xp.where(diverged, DIVERGED, mode)
    return moved, mode
