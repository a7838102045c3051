"""The policies a table evaluates, each a batch callable `act(depth (n, r, r), ft (n, 6)) ->
(n, 4)` grid values (mm, mm, deg, close): a training run's, an export folder's, one fixed
action, and the Flex&Flip baseline (`flexflip.py`)."""

from __future__ import annotations

import importlib.util
import sys
import tempfile
from pathlib import Path

import numpy as np

from flipbot_jax.env.actions import ActionGrid


def fixed_policy(text: str, grid: ActionGrid = ActionGrid()):
    """The same grid action "X,Z,THETA,CLOSE" (mm, mm, deg, 0/1) for every observation."""
    try:
        values = np.array([float(v) for v in text.split(",")])
    except ValueError:
        raise ValueError(f"fixed action must be four numbers X,Z,THETA,CLOSE, got {text!r}") \
            from None
    if values.shape != (4,):
        raise ValueError(f"fixed action must be four numbers X,Z,THETA,CLOSE, got {text!r}")
    snapped = grid.snap(grid.to_unit(values))
    if not np.allclose(snapped, values):
        raise ValueError(f"fixed action {text} is not on the action grid {grid.axes()}")
    return lambda depth, ft: np.broadcast_to(values, (len(depth), 4))


def load_exported(folder: Path):
    """The exported module's `Policy`, loaded from its folder (as the robot loads it)."""
    folder = Path(folder)
    path = folder / "flipbot_policy.py"
    if not path.is_file():
        raise ValueError(f"{folder} holds no flipbot_policy.py")
    spec = importlib.util.spec_from_file_location("flipbot_policy", path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules["flipbot_policy"] = mod
    spec.loader.exec_module(mod)
    try:
        return mod.Policy.load(folder)
    except mod.PolicyError as err:
        raise ValueError(str(err)) from None


def exported_policy(folder: Path):
    """A batch policy in grid values from an export folder's NumPy module."""
    policy = load_exported(folder)

    def act(depth, ft):
        out = []
        for d, f in zip(depth, ft):
            a = policy.act(d, f)
            out.append([a.x_mm, a.z_mm, a.theta_deg, float(a.close)])
        return np.array(out)

    act.manifest = policy.manifest
    return act


def run_policy(run: Path, expect_no_prop: bool = False, backend: str | None = None):
    """The deterministic policy of a training run's newest checkpoint (exported afresh: the
    same weights and arithmetic as the JAX policy, checked by the export parity test).
    Refuses a run trained with(out) F/T where the other is expected; warns when the run was
    trained on another physics backend than `backend`."""
    from flipbot_jax.export.export import export_checkpoint
    from flipbot_jax.training import checkpoint as ckpt_lib
    from flipbot_jax.training.config import TrainConfig

    run = Path(run)
    meta, _ = ckpt_lib.read_meta(run / "checkpoints")
    cfg = TrainConfig.from_dict(meta["config"])
    if expect_no_prop and not cfg.sac.no_prop:
        raise ValueError(f"--no-prop-checkpoint {run} was not trained with --no-prop")
    if not expect_no_prop and cfg.sac.no_prop:
        raise ValueError(f"--checkpoint {run} was trained with --no-prop: "
                         "pass it as --no-prop-checkpoint")
    if backend is not None and cfg.sim.backend != backend:
        print(f"warning: {run} was trained on physics backend {cfg.sim.backend!r}, "
              f"evaluated on {backend!r}", file=sys.stderr)
    folder = Path(tempfile.mkdtemp()) / "policy"
    export_checkpoint(run / "checkpoints", folder)
    return exported_policy(folder)
