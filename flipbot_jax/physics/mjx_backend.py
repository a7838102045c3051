"""MJX physics (backends "jax" and "warp"): the scene model, rollouts as `lax.scan`s, ray cast.

The JAX pipeline and MuJoCo Warp share MJX's API; they differ in how the model and data are
made and in how the swipe's program is laid out (`settle_look_touch`).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
from mujoco import mjx

from flipbot_jax.physics import backend, camera, cpu_linalg, mjcf, motion
from flipbot_jax.physics.config import WARP_DETERMINISM, SimConfig
from flipbot_jax.physics.scene import SceneMapper, SceneParams

# batched Cholesky on the CPU, without jaxlib 0.10's thread-pool deadlock (cpu_linalg.py)
cpu_linalg.install()

# rays cast side by side in the depth crop (a divisor of its 3,600 keeps every chunk full)
RAY_CHUNK = 360


def _warp_model(mj_model: mujoco.MjModel, determinism: str) -> mjx.Model:
    """The MuJoCo Warp model, warning on contact and constraint overflow only (the JAX
    pipeline stops at its iteration counts silently too), keeping the determinism guarantees
    `determinism` names (WARP_DETERMINISM): without them, Warp's GPU kernels gave identical
    inputs of one batch different outcomes (BENCHMARKS.md)."""
    try:
        import warp  # noqa: F401
    except ImportError as e:
        raise ImportError("sim field 'backend' is 'warp', which needs the warp-lang package: "
                          "pip install -e '.[warp]'") from e
    from mujoco.mjx.third_party.mujoco_warp import DeterminismType, OverflowType

    m = mjx.put_model(mj_model, impl="warp")
    quiet = int(OverflowType.ITERATIONS) | int(OverflowType.LS_ITERATIONS)
    opt = m.opt
    return m.replace(opt=opt.replace(_impl=opt._impl.replace(
        warn_overflow=opt._impl.warn_overflow & ~quiet,
        deterministic=sum(int(DeterminismType[g]) for g in WARP_DETERMINISM[determinism]))))


class MjxPhysics:
    """MJX's JAX pipeline or MuJoCo Warp; every method is a pure function of its arguments."""

    float_dtype = jnp.float32

    def __init__(self, cfg: SimConfig):
        if cfg.backend not in ("jax", "warp"):
            raise ValueError(f"MjxPhysics runs backends 'jax' and 'warp', not {cfg.backend!r}")
        self.cfg = cfg
        self.mj_model = mujoco.MjModel.from_xml_string(mjcf.build_xml(cfg.geometry, cfg.solver))
        self.mapper = SceneMapper(self.mj_model, cfg.geometry, cfg.physics)
        self.base_model = (_warp_model(self.mj_model, cfg.warp.determinism)
                           if cfg.backend == "warp" else mjx.put_model(self.mj_model, impl="jax"))
        # geoms welded to the world: MuJoCo Warp places them once, in make_data, and never
        # again, so initial_data places them from the scene's geom_pos (table, box wall)
        static = self.mj_model.body_weldid[self.mj_model.geom_bodyid] == 0
        if np.any(self.mj_model.geom_bodyid[static] != 0):
            raise ValueError("geoms welded to the world must sit on the world body")
        self.static_geoms = np.nonzero(static)[0]
        self.ray_origin, self.ray_dirs = camera.camera_rays(cfg.camera, cfg.geometry)
        self.wrist_qpos = int(self.mj_model.jnt_qposadr[self.mj_model.joint("wrist_x").id])
        self.sheet_bodies = self.mapper.ids["sheet_bodies"]

    # --- model and data --------------------------------------------------------------------
    def scene_model(self, p: SceneParams) -> mjx.Model:
        fields = self.mapper.model_fields(p, jnp)
        gravity = fields.pop("gravity")
        m = self.base_model
        return m.replace(opt=m.opt.replace(gravity=gravity), **fields)

    def initial_data(self, m: mjx.Model, p: SceneParams) -> mjx.Data:
        """The gripper hovering over the stack at rest, ready for `mjx.step`.

        Only the state (qpos, qvel, ctrl, warm start) is set: `mjx.step` computes the rest
        from it before it integrates, so an `mjx.forward` here would change nothing and
        compile the collision and constraint pipeline once more.
        """
        if self.cfg.backend == "warp":
            w = self.cfg.warp
            d = mjx.make_data(self.mj_model, impl="warp",
                              naconmax=w.max_batch * w.contacts_per_env,
                              njmax=w.constraints_per_env)
            g = jnp.asarray(self.static_geoms)
            d = d.replace(geom_xpos=d.geom_xpos.at[g].set(m.geom_pos[g]))
        else:
            d = mjx.make_data(m)
        hover = motion.hover_pose(self.cfg.motion, jnp)
        qpos = d.qpos.at[self.wrist_qpos:self.wrist_qpos + 3].set(hover)
        return d.replace(qpos=qpos, ctrl=hover)

    # --- rollouts --------------------------------------------------------------------------
    def rollout(self, m: mjx.Model, d: mjx.Data, ctrls: jax.Array,
                ft_window: tuple[int, int] | None = None,
                drag_steps: tuple[int, ...] | None = None) -> backend.Rollout:
        """Step through (T, 3) actuator targets, from `d` with the first of them.

        Each step's target reaches the step through the scan's carry (set at the end of the
        step before), not as the scan's slice of `ctrls`: XLA on a GPU hands a custom call
        such a slice in place, at another address on every step, and MuJoCo Warp, which
        replays a captured CUDA graph only for the addresses it was captured with, then
        recorded the step again at every one of an attempt's 360 steps (BENCHMARKS.md).

        ft_window: [start, stop) steps whose F/T readings are summed in the scan's carry;
        `Rollout.ft` is then their (6,) mean. Without it every step's reading is recorded:
        on a GPU a Warp step whose reading a scan recorded cost 2.3x one whose reading it
        did not (BENCHMARKS.md). The physics is the same either way.
        """
        if ctrls.ndim != 2 or ctrls.shape[0] == 0:
            raise ValueError(f"rollout controls must be (T >= 1, nu), got shape {ctrls.shape}")
        n = ctrls.shape[0]
        backend.check_window(ft_window, n)
        following = jnp.concatenate([ctrls[1:], ctrls[-1:]])
        if ft_window is None:
            def body(d, c_next):
                d = mjx.step(m, d)
                return d.replace(ctrl=c_next), (d.sensordata[:6], self.drag(d.xpos))

            with jax.named_scope("physics_rollout"):
                d, (ft, drag) = jax.lax.scan(body, d.replace(ctrl=ctrls[0]), following)
        else:
            start, stop = ft_window

            def summing_body(carry, xs):
                d, ft_sum = carry
                c_next, t = xs
                d = mjx.step(m, d)
                reading = d.sensordata[:6]
                ft_sum = ft_sum + jnp.where((t >= start) & (t < stop), reading, 0.0)
                return (d.replace(ctrl=c_next), ft_sum), self.drag(d.xpos)

            zero = jnp.zeros(6, d.sensordata.dtype)
            with jax.named_scope("physics_rollout"):
                (d, ft_sum), drag = jax.lax.scan(summing_body, (d.replace(ctrl=ctrls[0]), zero),
                                                 (following, jnp.arange(n)))
            ft = ft_sum / (stop - start)
        if drag_steps is not None:
            drag = drag[jnp.asarray(drag_steps, jnp.int32)]
        return backend.Rollout(data=d, ft=ft, drag=drag)

    def drag(self, xpos):
        """(K,) how far each sheet's outer link was dragged towards the spine (m)."""
        rest_x = (self.cfg.geometry.n_links - 1) * self.cfg.geometry.link_length_m
        return rest_x - xpos[self.sheet_bodies[:, -1], 0]

    def depth_image(self, m: mjx.Model, d: mjx.Data) -> jax.Array:
        """(res, res) z-depth in metres of the crop around the corner.

        The rays are cast RAY_CHUNK at a time: mjx.ray moves each ray into the frame of
        every geom, so casting all 3,600 at once held 2.85 MB per environment, and 32,768
        environments asked a GPU for 87 GiB (BENCHMARKS.md)."""
        cast = lambda v: mjx.ray(m, d, jnp.asarray(self.ray_origin), v, camera.GEOMGROUP)[0]
        with jax.named_scope("depth_raycast"):
            dist = jax.lax.map(cast, jnp.asarray(self.ray_dirs), batch_size=RAY_CHUNK)
        return camera.depth_from_distance(dist, jnp.asarray(self.ray_dirs), self.cfg.camera,
                                          jnp)

    def diverged(self, d: mjx.Data):
        return backend.is_diverged(d.qpos, d.qvel, jnp)

    def settle_look_touch(self, m, d, settle, look, tare_window, ft_window):
        """Warp: two rollouts around the look (`backend.two_rollouts`). The JAX pipeline: one
        scan (`_one_scan`), so a program holding the swipe compiles the MJX step once."""
        if self.cfg.backend == "warp":
            return backend.two_rollouts(self, m, d, settle, look, tare_window, ft_window)
        return self._one_scan(m, d, settle, look, tare_window, ft_window)

    def _one_scan(self, m, d_rest, settle, look, tare_window, ft_window):
        """The settle and the touch as one `lax.scan` over their physics steps. The look is
        taken inside the scan at the first step after the settle (a conditional on the step
        index, the same for every environment of a batch, so the ray cast runs once and not
        on every step). Only the geoms' poses enter the conditional: with the whole data as
        its operand, XLA on a GPU copied every field of the scan's carry at every step (1.35 GB
        a step at 8,192 environments) before MuJoCo Warp's step, which updates the carry in
        place (BENCHMARKS.md)."""
        def look_at(geom_poses):
            geom_xpos, geom_xmat = geom_poses
            return look(d_rest.replace(geom_xpos=geom_xpos, geom_xmat=geom_xmat))

        unplanned = jax.tree.map(lambda s: jnp.zeros(s.shape, s.dtype),
                                 jax.eval_shape(look_at, (d_rest.geom_xpos, d_rest.geom_xmat)))
        n_settle, n_touch = settle.shape[0], unplanned.touch.shape[0]
        backend.check_window(tare_window, n_settle)
        backend.check_window(ft_window, n_touch)

        def body(carry, t):
            d, plan = carry
            plan = jax.lax.cond(t == n_settle, look_at, lambda _: plan,
                                (d.geom_xpos, d.geom_xmat))
            ctrl = jnp.where(t < n_settle, settle[jnp.minimum(t, n_settle - 1)],
                             plan.touch[jnp.clip(t - n_settle, 0, n_touch - 1)])
            d = mjx.step(m, d.replace(ctrl=ctrl))
            return (d, plan), d.sensordata[:6]

        with jax.named_scope("physics_rollout"):
            (d, seen), readings = jax.lax.scan(body, (d_rest, unplanned),
                                               jnp.arange(n_settle + n_touch))
        free, sensed = slice(*tare_window), slice(*ft_window)
        return (d, seen, readings[:n_settle][free].mean(axis=0),
                readings[n_settle:][sensed].mean(axis=0))
