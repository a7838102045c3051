"""Flex&Flip baseline (after Jiang et al., IROS 2019), as the Flipbot paper describes it.

A non-learning controller: no F/T, no learning. The sheet is a linear elastic strip whose
deformation under the finger is the minimum-bending-energy curve (elastica). The finger must
push the top sheet into a buckle that the gripper can pinch. Quasi-statically, the friction
the pressed finger transmits, mu_pad * N, must reach

    P(t) = P_buckle + P_drag = pi^2 EI / (K * L)^2 + mu_sheet * W,

the first-mode buckling load of the free strip (EI = E w t^3 / 12, clamped at the far end and
pinned under the finger, K = 0.7) plus the friction of the sheet's weight W on the next one.
For stacks (the paper's extension) each paper type's **thickness is hard-coded**; E, density
and friction are those of a generic paper (printer paper of Table II), so

    N(t) proportional to  a * t^3 + b * t.

The press depth follows the finger's compliance, z = -N / k. Real soft fingers and this
simulation's contact add compliance the strip model does not see, so k is calibrated once, on
the paper the controller is set up with: printer paper, book, 0 deg, where 3 mm is the centre
of C MuJoCo's one-sheet band (`bench/action_landscape.py --physics c`). For other papers only
t changes. x = 0 (at the sensed corner), theta = 0 and close = 1 come from the same set-up. The
controller ignores tilt, as Flex&Flip does. Depth is read only to find the corner (done by the
shared swipe); the action does not depend on any sensor reading.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from flipbot_jax.env.actions import ActionGrid
from flipbot_jax.papers import PRINTER, Paper


@dataclasses.dataclass(frozen=True)
class FlexFlipModel:
    youngs_modulus_gpa: float = PRINTER.youngs_modulus_gpa   # generic paper
    density_kg_m3: float = PRINTER.density_gsm / PRINTER.thickness_mm   # g/m^2 per mm = kg/m^3
    sheet_friction: float = PRINTER.static_friction
    width_m: float = 0.15                 # sheet width (the simulated sheet's)
    free_length_m: float = 0.15           # strip between the finger and where it is held
    length_m: float = 0.16                # sheet length (weight)
    effective_length_factor: float = 0.7  # clamped - pinned
    calibration_depth_mm: float = 3.0     # press depth for printer paper (set-up)
    calibration_paper: Paper = PRINTER
    x_mm: float = 0.0
    theta_deg: float = 0.0

    def push_force(self, thickness_mm: float) -> float:
        """P(t) in N: buckling load plus the drag of the sheet's weight."""
        t = thickness_mm * 1e-3
        ei = self.youngs_modulus_gpa * 1e9 * self.width_m * t**3 / 12.0
        buckle = math.pi**2 * ei / (self.effective_length_factor * self.free_length_m) ** 2
        weight = self.density_kg_m3 * t * self.width_m * self.length_m * 9.81
        return buckle + self.sheet_friction * weight

    def action(self, thickness_mm: float, grid: ActionGrid = ActionGrid()) -> np.ndarray:
        """(x mm, z mm, theta deg, close) on the grid for a paper of the given thickness."""
        ratio = self.push_force(thickness_mm) / self.push_force(
            self.calibration_paper.thickness_mm)
        values = np.array([self.x_mm, -self.calibration_depth_mm * ratio, self.theta_deg, 1.0])
        return grid.snap(grid.to_unit(values))


def flexflip_policy(paper: Paper, model: FlexFlipModel = FlexFlipModel(),
                    grid: ActionGrid = ActionGrid()):
    """A batch policy (depth, ft) -> grid values for a scene of this paper (thickness known)."""
    values = model.action(paper.thickness_mm, grid)
    return lambda depth, ft: np.broadcast_to(values, (len(depth), 4)).copy()
