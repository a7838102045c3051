"""The MJX environment on the CPU, with short phases: shapes, one program for all scenes,
identical inputs give identical outcomes, divergence is caught, MJX agrees with C MuJoCo."""

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from flipbot_jax import env as env_lib
from flipbot_jax import papers, scene, schedule
from flipbot_jax.sim import SimConfig

# one worker compiles the MJX environment once for all these tests (pytest-xdist --dist loadgroup)
pytestmark = pytest.mark.xdist_group("mjx_env")

SHORT = schedule.MotionConfig(settle_steps=20, descend_steps=20, inflate_steps=10, rub_steps=10,
                              sense_steps=10, ft_average_steps=5, move_steps=10, flex_steps=20,
                              hold_steps=10)


@pytest.fixture(scope="module")
def env():
    scenes = env_lib.SceneDistribution(scenarios=("book", "box", "single"),
                                       papers=("printer", "coated", "plastic"),
                                       tilts_deg=(0.0, 30.0, 60.0))
    return env_lib.PaperStackEnv(env_lib.EnvConfig(sim=SimConfig(motion=SHORT), scenes=scenes))


@pytest.fixture(scope="module")
def compiled(env):
    return jax.jit(env.batch_reset_to), jax.jit(env.batch_step)


def fixed_scenes(specs):
    return scene.stack_scenes([scene.nominal_scene(s, papers.BUILTIN_PAPERS[p], t)
                               for s, p, t in specs])


def test_reset_step_shapes_and_one_program_for_all_scenes(env, compiled):
    reset_to, step = compiled
    a = fixed_scenes([("book", "printer", 0.0), ("box", "coated", 30.0),
                      ("single", "plastic", 60.0), ("book", "printer", 0.0)])
    b = fixed_scenes([("box", "plastic", 60.0), ("single", "printer", 0.0),
                      ("book", "coated", 30.0), ("book", "plastic", 45.0)])
    sa = reset_to(a, jax.random.PRNGKey(0))
    sb = reset_to(b, jax.random.PRNGKey(1))
    assert sa.swipe.obs.depth.shape == (4, 60, 60) and sa.swipe.obs.ft.shape == (4, 6)
    actions = jnp.array([[0.0, 0.2, -1.0, 1.0]] * 4)
    na, ia = step(sa, actions)
    nb, ib = step(sb, actions)
    assert reset_to._cache_size() == 1 and step._cache_size() == 1
    for info, nxt in ((ia, na), (ib, nb)):
        assert set(np.unique(np.asarray(info.reward))) <= {0.0, 1.0}
        assert np.isfinite(np.asarray(nxt.swipe.obs.depth)).all()
        assert np.isfinite(np.asarray(nxt.swipe.obs.ft)).all()
        assert (np.asarray(info.duration_s) > 10).all()
    # identical inputs in one batch give identical outcomes (envs 0 and 3 of batch a)
    np.testing.assert_array_equal(np.asarray(sa.swipe.obs.ft[0]), np.asarray(sa.swipe.obs.ft[3]))
    assert int(ia.sheets_moved[0]) == int(ia.sheets_moved[3])
    # the depth crop sees the stack top where the scene puts it
    c = env.cfg.sim.camera
    surf = [env.sim.mapper.surface_height(jax.tree.map(lambda x: np.asarray(x)[i], a)) for i in range(4)]
    centre = np.median(np.asarray(sa.swipe.obs.depth)[:, 26:34, 22:30], axis=(1, 2))
    np.testing.assert_allclose(centre, c.height_m - np.array(surf), atol=1.5e-3)


def test_diverged_env_is_caught_and_reset(env, compiled):
    reset_to, step = compiled
    s = reset_to(fixed_scenes([("book", "printer", 0.0)] * 4), jax.random.PRNGKey(2))
    qvel = s.swipe.data.qvel.at[0].set(jnp.nan)
    s = s.replace(swipe=s.swipe.replace(data=s.swipe.data.replace(qvel=qvel)))
    nxt, info = step(s, jnp.zeros((4, 4)).at[:, 3].set(1.0))
    assert bool(info.diverged[0]) and float(info.reward[0]) == 0.0
    assert int(info.mode[0]) == 4 and not bool(info.diverged[1])
    assert int(nxt.diverged[0]) == 1
    assert np.isfinite(np.asarray(nxt.swipe.obs.ft)).all()
    assert np.isfinite(np.asarray(nxt.swipe.data.qpos)).all()


def test_mjx_matches_c_mujoco_on_a_short_rollout(env):
    """Same MJCF and scene, settle + swipe (90 steps): sheet and finger positions agree."""
    from flipbot_jax.cmujoco import CSimulator

    p = scene.nominal_scene("book", papers.PRINTER, 30.0)
    csim = CSimulator(env.cfg.sim)
    m_c = csim.scene_model(p)
    sim = env.sim

    @jax.jit
    def mjx_run(p):
        m = sim.scene_model(p)
        d = sim.initial_data(m, p)
        ctrl = jnp.concatenate([schedule.settle_controls(SHORT, jnp),
                                schedule.swipe_controls(csim.mapper.surface_height(p, jnp), 0.008,
                                                        jnp.zeros(2), SHORT, jnp)[0]])
        d, ft, _ = sim.rollout(m, d, ctrl)
        return d.qpos, ft

    qpos_mjx, ft_mjx = mjx_run(jax.tree.map(jnp.asarray, p))
    ctrl = np.concatenate([schedule.settle_controls(SHORT),
                           schedule.swipe_controls(csim.mapper.surface_height(p), 0.008,
                                                   np.zeros(2), SHORT)[0]])
    traj, sens = csim.rollout([m_c], csim.initial_state(m_c)[None], ctrl[None])
    qpos_c = traj[0, -1, 1:1 + m_c.nq]
    slide = np.array([m_c.jnt_type[m_c.dof_jntid[i]] == 2 for i in range(m_c.nv)])
    err = np.abs(np.asarray(qpos_mjx) - qpos_c)
    assert err[slide].max() < 2e-4, err[slide].max()      # metres (slides)
    assert err[~slide].max() < 2e-2, err[~slide].max()    # radians (hinges)
    np.testing.assert_allclose(np.asarray(ft_mjx)[-1, [0, 2]], sens[0, -1, [0, 2]], atol=0.02)


def test_mjx_env_state_checkpoint_roundtrip(env, compiled, tmp_path):
    """The whole MJX env state (physics data included) survives an orbax save and restore."""
    from flipbot_jax import checkpoint as ckpt_lib
    from flipbot_jax.training import PRESETS

    reset_to, _ = compiled
    s = reset_to(fixed_scenes([("box", "coated", 30.0)] * 4), jax.random.PRNGKey(5))
    learner = {"w": jnp.ones(3)}
    mgr = ckpt_lib.manager(tmp_path / "ck", 2)
    ckpt_lib.save(mgr, 1, learner, s, PRESETS["tiny"], {"iteration": 1})
    _, restored, counters = ckpt_lib.restore_latest(mgr, learner, s, PRESETS["tiny"])
    assert counters["iteration"] == 1
    for a, b in zip(jax.tree.leaves(s), jax.tree.leaves(restored)):
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b))
