"""The MuJoCo Warp backend behind the same interface (needs warp-lang): it steps the traced
scene fields of a batch as the JAX pipeline does. Skipped where Warp is not installed (CI
installs the project's own dependencies only)."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

pytest.importorskip("warp")

from flipbot_jax import papers  # noqa: E402
from flipbot_jax.physics import motion, scene  # noqa: E402
from flipbot_jax.physics.backend import make_physics  # noqa: E402
from flipbot_jax.physics.config import SimConfig, WarpConfig  # noqa: E402


def settled(backend, scenes):
    """Drag of each sheet after the settle (the gripper hovering), for a batch of scenes."""
    sim = make_physics(SimConfig(backend=backend, warp=WarpConfig(max_batch=len(scenes))))
    ctrls = jnp.asarray(motion.settle_controls(sim.cfg.motion, np))

    def one(p):
        m = sim.scene_model(p)
        return sim.rollout(m, sim.initial_data(m, p), ctrls, drag_steps=(len(ctrls) - 1,)).drag[0]

    return np.asarray(jax.jit(jax.vmap(one))(scene.stack_scenes(scenes)))


def test_warp_keeps_each_scene_of_a_batch_where_jax_does():
    """A book flat, a box at 60 deg (its sheets rest on the box wall, a geom of the world that
    the scene moves into place: Warp places such geoms once, in make_data, so a wrong
    placement lets the sheets slide centimetres) and a book at 60 deg, in one batch."""
    specs = [("book", "printer", 0.0), ("box", "printer", 60.0), ("book", "coated", 60.0)]
    scenes = [scene.nominal_scene(s, papers.BUILTIN_PAPERS[p], t) for s, p, t in specs]
    drag_jax, drag_warp = settled("jax", scenes), settled("warp", scenes)
    assert np.all(np.abs(drag_jax) < 0.004), drag_jax
    np.testing.assert_allclose(drag_warp, drag_jax, atol=0.001)


def test_warp_model_keeps_the_determinism_it_is_told():
    """Identical inputs must give identical outcomes; Warp's GPU kernels did not without its
    deterministic mode (BENCHMARKS.md)."""
    from mujoco.mjx.third_party.mujoco_warp import DeterminismType

    def mode(name):
        cfg = SimConfig(backend="warp", warp=WarpConfig(max_batch=1, determinism=name))
        return make_physics(cfg).base_model.opt._impl.deterministic

    assert mode("all") == int(DeterminismType.ALL)
    assert mode("order") == int(DeterminismType.CONTACTS) | int(DeterminismType.CONSTRAINT)
    assert mode("none") == 0


def test_warp_swipe_runs_in_the_environment():
    """The environment on Warp's CPU backend: a reset and a step of two scenes, finite."""
    from flipbot_jax.env.env import EnvConfig, PaperStackEnv, jitted_reset_and_step

    cfg = SimConfig(backend="warp", motion=motion.SHORT_MOTION, warp=WarpConfig(max_batch=2))
    reset_to, step, _ = jitted_reset_and_step(PaperStackEnv(EnvConfig(sim=cfg)))
    specs = [("book", "printer", 0.0), ("box", "coated", 30.0)]
    p = scene.stack_scenes([scene.nominal_scene(s, papers.BUILTIN_PAPERS[k], t)
                            for s, k, t in specs])
    s = reset_to(p, jax.random.PRNGKey(3))
    s, info = step(s, jnp.zeros((2, 4)))
    assert np.isfinite(np.asarray(s.swipe.obs.depth)).all()
    assert not np.asarray(info.diverged).any()
