"""The MuJoCo Warp implementation behind the same simulator (opt-in, needs warp-lang): it
steps the traced scene fields of a batch as the JAX pipeline does. Skipped where Warp is not
installed (CI installs the project's own dependencies only)."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

pytest.importorskip("warp")

from flipbot_jax import papers, scene, schedule  # noqa: E402
from flipbot_jax.sim import SimConfig, Simulator  # noqa: E402


def settled(impl, scenes):
    """Drag of each sheet after the settle (the gripper hovering), for a batch of scenes."""
    sim = Simulator(SimConfig(impl=impl, warp_max_batch=len(scenes)))
    ctrls = jnp.asarray(schedule.settle_controls(sim.cfg.motion, np))

    def one(p):
        m = sim.scene_model(p)
        drag = sim.rollout(m, sim.initial_data(m, p), ctrls).drag
        return drag[-1]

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


def test_warp_model_runs_in_warps_deterministic_mode():
    """Identical inputs must give identical outcomes (the environment issue); Warp's GPU
    kernels did not without its deterministic mode (BENCHMARKS.md)."""
    from mujoco.mjx.third_party.mujoco_warp import DeterminismType

    sim = Simulator(SimConfig(impl="warp", warp_max_batch=1))
    assert sim.base_model.opt._impl.deterministic == int(DeterminismType.ALL)
    # the settings that measure what determinism costs keep fewer guarantees
    order = Simulator(SimConfig(impl="warp", warp_max_batch=1, warp_determinism="order"))
    assert order.base_model.opt._impl.deterministic == (int(DeterminismType.CONTACTS)
                                                        | int(DeterminismType.CONSTRAINT))
    none = Simulator(SimConfig(impl="warp", warp_max_batch=1, warp_determinism="none"))
    assert none.base_model.opt._impl.deterministic == 0


def test_warp_graph_mode_and_kept_graphs_reach_warp():
    """The graph capture mode is MJX's; a larger graph cache reaches every Warp call site of
    a program, the batched step included (registered when the scan's body is batched, after
    it was traced), by the time the program is lowered; by default Warp keeps its own 32."""
    import warp

    from flipbot_jax.env import EnvConfig, PaperStackEnv
    from flipbot_jax.sim import warp_call_sites

    staged = Simulator(SimConfig(impl="warp", warp_max_batch=1, warp_graph_mode="warp_staged"))
    assert staged.base_model.opt._impl.graph_mode == warp.JaxCallableGraphMode.WARP_STAGED

    default = PaperStackEnv(EnvConfig(sim=SimConfig(impl="warp", warp_max_batch=2)))
    jax.jit(lambda k: default.batch_reset(k, 2)).lower(jax.random.PRNGKey(0))
    assert warp_call_sites()   # Warp's registry is found
    assert all(c.graph_cache_max == 32 for c in warp_call_sites())

    kept = PaperStackEnv(EnvConfig(sim=SimConfig(impl="warp", warp_max_batch=2,
                                                 warp_graph_cache=100)))
    jax.jit(lambda k: kept.batch_reset(k, 2)).lower(jax.random.PRNGKey(0))
    assert len(warp_call_sites()) >= 2   # the step traced, and batched
    assert all(c.graph_cache_max >= 100 for c in warp_call_sites())


def test_warp_swipe_is_the_same_in_both_layouts():
    """The swipe as two rollouts around its look (Warp's default) and as one scan with the
    look inside it step the same physics: on Warp's CPU backend their post-swipe states and
    observations are bit-identical (SimConfig.swipe_program)."""
    import dataclasses

    from flipbot_jax.swipe import swipe

    specs = [("book", "printer", 0.0), ("box", "coated", 30.0)]
    p = scene.stack_scenes([scene.nominal_scene(s, papers.BUILTIN_PAPERS[k], t)
                            for s, k, t in specs])
    keys = jax.random.split(jax.random.PRNGKey(3), len(specs))
    cfg = SimConfig(impl="warp", warp_max_batch=len(specs), motion=schedule.SHORT_MOTION)
    results = []
    for layout in ("two_rollouts", "one_scan"):
        sim = Simulator(dataclasses.replace(cfg, swipe_program=layout))
        out = jax.jit(jax.vmap(lambda p, k: swipe(sim, sim.scene_model(p), p, k)))(p, keys)
        results.append((out.data.qpos, out.data.qvel, out.obs.ft, out.obs.depth, out.end_pose))
    for two, one in zip(*results):
        np.testing.assert_array_equal(np.asarray(two), np.asarray(one))
