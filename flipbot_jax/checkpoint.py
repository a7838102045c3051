"""Orbax checkpoints of the whole training state (learner, replay buffer, env, RNG, counters).

Saves are atomic (orbax writes to a temporary directory and renames it when complete), so
`latest_step` never returns an unfinished save. A state holding non-finite values is refused.
"""

from __future__ import annotations

from importlib import metadata
from pathlib import Path

import jax
import numpy as np
import orbax.checkpoint as ocp

# config fields that may change between a run and its resume (they change no shape)
RESUMABLE_CHANGES = {"iterations", "checkpoint_every", "keep_checkpoints", "max_minutes",
                     "eval_attempts"}


def package_versions() -> dict:
    out = {}
    for name in ("jax", "jaxlib", "mujoco", "mujoco-mjx", "flax", "optax", "orbax-checkpoint",
                 "numpy"):
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = None
    return out


def manager(directory: Path, keep: int) -> ocp.CheckpointManager:
    options = ocp.CheckpointManagerOptions(max_to_keep=keep, enable_async_checkpointing=False)
    return ocp.CheckpointManager(Path(directory).absolute(), options=options)


def _env_tree(env_state):
    """The saveable arrays of an env state (C backend: models are rebuilt from scenes)."""
    if hasattr(env_state, "models"):
        return dict(scenes=env_state.scenes, states=env_state.states, obs=env_state.obs,
                    end_poses=env_state.end_poses, swipe_diverged=env_state.swipe_diverged,
                    key=env_state.key)
    return env_state


def _flat(tree) -> dict:
    """{path: leaf} without zero-size leaves (orbax cannot store them; MJX data has some)."""
    out = {}
    for path, leaf in jax.tree_util.tree_leaves_with_path(tree):
        if np.size(leaf) > 0:
            name = "".join(c if c.isalnum() else "_" for c in jax.tree_util.keystr(path))
            out[name.strip("_")] = leaf
    return out


def _unflat(flat: dict, template):
    paths_leaves, treedef = jax.tree_util.tree_flatten_with_path(template)
    leaves = []
    for path, leaf in paths_leaves:
        name = "".join(c if c.isalnum() else "_" for c in jax.tree_util.keystr(path)).strip("_")
        leaves.append(flat[name] if np.size(leaf) > 0 else leaf)
    return jax.tree_util.tree_unflatten(treedef, leaves)


def _finite(tree) -> bool:
    for x in jax.tree.leaves(tree):
        a = np.asarray(x)
        if np.issubdtype(a.dtype, np.floating) and not np.isfinite(a).all():
            return False
    return True


def save(mgr: ocp.CheckpointManager, step: int, learner, env_state, cfg, counters: dict) -> None:
    if not _finite(learner):
        raise ValueError("refusing to checkpoint a learner state with non-finite values")
    meta = dict(config=cfg.to_dict(), counters=counters, versions=package_versions(),
                format="flipbot_jax/1")
    mgr.save(step, args=ocp.args.Composite(
        learner=ocp.args.StandardSave(learner),
        env=ocp.args.StandardSave(_flat(_env_tree(env_state))),
        meta=ocp.args.JsonSave(meta)))
    mgr.wait_until_finished()


def check_config(saved: dict, current: dict, prefix: str = "") -> None:
    """Raise if a shape- or behaviour-changing config field differs from the checkpoint's."""
    for k, v in saved.items():
        if k in RESUMABLE_CHANGES and not prefix:
            continue
        cur = current.get(k)
        if isinstance(v, dict) and isinstance(cur, dict):
            check_config(v, cur, prefix + k + ".")
        elif _normal(v) != _normal(cur):
            raise ValueError(f"checkpoint was made with {prefix}{k} = {v!r}, the config now has "
                             f"{cur!r}; resume with the same value")


def _normal(v):
    return [_normal(x) for x in v] if isinstance(v, (list, tuple)) else v


def restore_latest(mgr: ocp.CheckpointManager, learner_template, env_template, cfg):
    """(learner, env_state, counters) of the newest finished checkpoint, or None."""
    step = mgr.latest_step()
    if step is None:
        return None
    meta = mgr.restore(step, args=ocp.args.Composite(meta=ocp.args.JsonRestore()))["meta"]
    if meta.get("format") != "flipbot_jax/1":
        raise ValueError(f"checkpoint {step} is not a flipbot_jax checkpoint")
    check_config(meta["config"], cfg.to_dict())
    env_template = _env_tree(env_template)
    restored = mgr.restore(step, args=ocp.args.Composite(
        learner=ocp.args.StandardRestore(learner_template),
        env=ocp.args.StandardRestore(_flat(env_template))))
    learner = restored["learner"]
    if not _finite(learner):
        raise ValueError(f"checkpoint {step} holds non-finite values")
    return learner, _unflat(restored["env"], env_template), meta["counters"]


def read_meta(checkpoint_dir: Path, step: int | None = None) -> tuple[dict, int]:
    """(meta, step) of a checkpoint folder's newest (or given) finished checkpoint."""
    path = Path(checkpoint_dir)
    if not path.is_dir():
        raise ValueError(f"checkpoint folder {checkpoint_dir} does not exist")
    mgr = ocp.CheckpointManager(path.absolute(),
                                options=ocp.CheckpointManagerOptions(read_only=True))
    step = mgr.latest_step() if step is None else step
    if step is None:
        raise ValueError(f"no finished checkpoint under {checkpoint_dir}")
    meta = mgr.restore(step, args=ocp.args.Composite(meta=ocp.args.JsonRestore()))["meta"]
    if meta.get("format") != "flipbot_jax/1":
        raise ValueError(f"{checkpoint_dir} step {step} is not a flipbot_jax checkpoint")
    return meta, step
