"""C MuJoCo physics (backend "c"): float64, stepped on every CPU core by `mujoco.rollout`.

An adapter behind the same interface as MJX: the stages call it from JAX, and each operation
runs on the host through `jax.pure_callback` with the whole batch that `vmap` gathered
(vmap_method "broadcast_all"), so one `mujoco.rollout` call steps every environment of a batch
on every core. Its state is C MuJoCo's full physics state (float64, `mjSTATE_FULLPHYSICS`); its
model is the scene's parameters, from which each call builds the C models (the mapping in
NumPy float64). Float64 values cross into JAX as float64 arrays (`jax_explicit_x64_dtypes`
'allow', set by the package), so the touch is planned from C's depth at C's precision.
"""

from __future__ import annotations

import functools
import math
import os
import threading

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
from mujoco import rollout as mj_rollout

from flipbot_jax.physics import backend, camera, mjcf, motion
from flipbot_jax.physics.config import SimConfig
from flipbot_jax.physics.scene import SceneMapper, SceneParams, apply_to_mjmodel

STATE_SPEC = mujoco.mjtState.mjSTATE_FULLPHYSICS
CHUNK = 256   # environments per mujoco.rollout call: bounds the trajectories held at once


def _check_float64() -> None:
    if getattr(jax.config.jax_explicit_x64_dtypes, "name", None) != "ALLOW":
        raise RuntimeError("sim field 'backend' is 'c', which needs JAX's explicit float64 "
                           "(jax.config.update('jax_explicit_x64_dtypes', 'allow'); "
                           "importing flipbot_jax sets it)")


def was_reset(start_times: np.ndarray, times: np.ndarray) -> np.ndarray:
    """(n,) whether C MuJoCo reset each rollout's data, which it does to an unstable
    simulation: its time jumps back (start_times (n,), times (n, T) after each step)."""
    times = np.concatenate([np.asarray(start_times)[:, None], times], axis=1)
    return (np.diff(times, axis=1) < 0).any(axis=1)


def host_call(fn, out_like, *args):
    """`fn(*args)` on the host for a batch: `fn` takes NumPy arrays with one leading batch axis
    and returns a pytree shaped like `out_like` (ShapeDtypeStructs of one environment) with
    that axis. Works under jit and any number of vmaps; float64 crosses as uint32 pairs, since
    a callback's results cannot be declared float64."""
    flat, tree = jax.tree.flatten(args)
    core = [jnp.ndim(x) for x in flat]
    wide = [jnp.result_type(x) == jnp.float64 for x in flat]
    flat = [jax.lax.bitcast_convert_type(x, jnp.uint32) if w else x for x, w in zip(flat, wide)]
    outs, out_tree = jax.tree.flatten(out_like)
    out_wide = [o.dtype == jnp.float64 for o in outs]
    specs = [jax.ShapeDtypeStruct(o.shape + (2,), jnp.uint32) if w else o
             for o, w in zip(outs, out_wide)]

    def on_host(*xs):
        xs = [np.asarray(x, order="C") for x in xs]   # (not ascontiguousarray: it makes 0-d 1-d)
        xs = [x.view(np.float64)[..., 0] if w else x for x, w in zip(xs, wide)]
        lead = xs[0].shape[:xs[0].ndim - core[0]]
        n = math.prod(lead)
        batch = [x.reshape((n,) + x.shape[x.ndim - c:]) for x, c in zip(xs, core)]
        results = jax.tree.leaves(fn(*jax.tree.unflatten(tree, batch)))
        shaped = []
        for r, o, w in zip(results, outs, out_wide):
            r = np.asarray(r, np.float64 if w else o.dtype).reshape(lead + o.shape)
            shaped.append(np.asarray(r, order="C").view(np.uint32).reshape(r.shape + (2,))
                          if w else r)
        return shaped

    got = jax.pure_callback(on_host, specs, *flat, vmap_method="broadcast_all")
    got = [jax.lax.bitcast_convert_type(g, jnp.float64) if w else g
           for g, w in zip(got, out_wide)]
    return jax.tree.unflatten(out_tree, got)


class CPhysics:
    """C MuJoCo behind the backend interface; batches run on `threads` CPU threads."""

    float_dtype = jnp.float64

    def __init__(self, cfg: SimConfig, threads: int | None = None, record: bool = False):
        _check_float64()
        self.cfg = cfg
        # with `record`, every rollout's whole trajectory, on the host, in the order they ran:
        # [(scenes, (n, T, nstate) states)], for pictures (flipbot_jax/render.py)
        self.recorded = [] if record else None
        self.mj_model = mujoco.MjModel.from_xml_string(mjcf.build_xml(cfg.geometry, cfg.solver))
        self.mapper = SceneMapper(self.mj_model, cfg.geometry, cfg.physics)
        self.threads = threads or os.cpu_count() or 1
        self._datas = [mujoco.MjData(self.mj_model) for _ in range(self.threads)]
        self._lock = threading.Lock()   # one batch at a time on the shared per-thread data
        self.ray_origin, self.ray_dirs = camera.camera_rays(cfg.camera, cfg.geometry)
        self.wrist_qpos = int(self.mj_model.jnt_qposadr[self.mj_model.joint("wrist_x").id])
        self.sheet_bodies = self.mapper.ids["sheet_bodies"]
        self.nstate = mujoco.mj_stateSize(self.mj_model, STATE_SPEC)
        m = self.mj_model
        self._qpos = slice(1, 1 + m.nq)
        self._qvel = slice(1 + m.nq, 1 + m.nq + m.nv)

    # --- the interface (traced) -----------------------------------------------------------
    def scene_model(self, p: SceneParams) -> SceneParams:
        """The C models are built from the scene's parameters in each host call."""
        return p

    def initial_data(self, m: SceneParams, p: SceneParams) -> jax.Array:
        """(nstate,) float64 full physics state: the stack at rest, the gripper hovering."""
        return host_call(self._initial_states, self._state_like(), p)

    def rollout(self, m: SceneParams, d: jax.Array, ctrls: jax.Array,
                ft_window: tuple[int, int] | None = None,
                drag_steps: tuple[int, ...] | None = None) -> backend.Rollout:
        if ctrls.ndim != 2 or ctrls.shape[0] == 0:
            raise ValueError(f"rollout controls must be (T >= 1, nu), got shape {ctrls.shape}")
        n = ctrls.shape[0]
        backend.check_window(ft_window, n)
        k = self.cfg.geometry.n_sheets
        f64 = jnp.float64
        like = (self._state_like(),
                jax.ShapeDtypeStruct((6,) if ft_window else (n, 6), f64),
                jax.ShapeDtypeStruct((len(drag_steps) if drag_steps is not None else n, k), f64))
        run = functools.partial(self._rollouts, ft_window=ft_window,
                                drag_steps=None if drag_steps is None else tuple(drag_steps))
        state, ft, drag = host_call(run, like, m, d, ctrls.astype(f64))
        return backend.Rollout(data=state, ft=ft, drag=drag)

    def depth_image(self, m: SceneParams, d: jax.Array) -> jax.Array:
        r = self.cfg.camera.resolution
        return host_call(self._depth_images, jax.ShapeDtypeStruct((r, r), jnp.float64), m, d)

    def diverged(self, d: jax.Array) -> jax.Array:
        return backend.is_diverged(d[self._qpos], d[self._qvel], jnp)

    def settle_look_touch(self, m, d, settle, look, tare_window, ft_window):
        return backend.two_rollouts(self, m, d, settle, look, tare_window, ft_window)

    def _state_like(self):
        return jax.ShapeDtypeStruct((self.nstate,), jnp.float64)

    # --- on the host (NumPy batches) --------------------------------------------------------
    def models(self, scenes: SceneParams) -> list[mujoco.MjModel]:
        """The C model of each scene of a batch (leaves with a leading axis)."""
        n = len(np.asarray(scenes.scenario))
        as_f64 = lambda x: x.astype(np.float64) if x.dtype.kind == "f" else x
        return [apply_to_mjmodel(self.mj_model, self.mapper,
                                 jax.tree.map(lambda x: as_f64(np.asarray(x)[i]), scenes))
                for i in range(n)]

    def _initial_states(self, scenes: SceneParams) -> np.ndarray:
        hover = motion.hover_pose(self.cfg.motion)
        states = []
        for m in self.models(scenes):
            d = mujoco.MjData(m)
            d.qpos[self.wrist_qpos:self.wrist_qpos + 3] = hover
            d.ctrl[:] = hover
            mujoco.mj_forward(m, d)
            state = np.empty(self.nstate)
            mujoco.mj_getState(m, d, state, STATE_SPEC)
            states.append(state)
        return np.stack(states)

    def _rollouts(self, scenes, states, ctrls, ft_window, drag_steps):
        """(n, nstate) final states, the F/T window's (n, 6) mean or every (n, T, 6) reading,
        the (n, S, K) drag. C MuJoCo resets an unstable simulation's data (its time jumps back);
        such a rollout, and one from a non-finite state (not stepped), ends non-finite."""
        models = self.models(scenes)
        bad = ~np.isfinite(states).all(axis=1)
        if bad.any():
            states = states.copy()
            states[bad] = self._initial_states(jax.tree.map(lambda x: np.asarray(x)[bad],
                                                            scenes))
        traj, sens = [], []
        with self._lock:
            for lo in range(0, len(models), CHUNK):
                t, s = mj_rollout.rollout(models[lo:lo + CHUNK], self._datas,
                                          np.ascontiguousarray(states[lo:lo + CHUNK]),
                                          np.ascontiguousarray(ctrls[lo:lo + CHUNK]))
                traj.append(t), sens.append(s)
        traj, sens = np.concatenate(traj), np.concatenate(sens)
        if self.recorded is not None:
            self.recorded.append((scenes, traj))
        unstable = bad | was_reset(states[:, 0], traj[:, :, 0])
        final = traj[:, -1].copy()
        final[unstable, self._qvel] = np.nan
        ft = (sens[:, slice(*ft_window), :6].mean(axis=1) if ft_window else sens[:, :, :6])
        steps = range(traj.shape[1]) if drag_steps is None else drag_steps
        k = self.cfg.geometry.n_sheets
        drag = np.array([self._drag(m, tr[list(steps)]) for m, tr in zip(models, traj)]
                        ).reshape(len(models), len(steps), k)
        return final, ft, drag

    def _drag(self, m: mujoco.MjModel, states: np.ndarray) -> np.ndarray:
        """(S, K) how far each sheet's outer link was dragged towards the spine (m), in each
        of (S, nstate) states."""
        d = mujoco.MjData(m)
        g = self.cfg.geometry
        out = []
        for state in states:
            mujoco.mj_setState(m, d, state, STATE_SPEC)
            mujoco.mj_kinematics(m, d)
            out.append((g.n_links - 1) * g.link_length_m - d.xpos[self.sheet_bodies[:, -1], 0])
        return np.array(out).reshape(len(states), g.n_sheets)

    def _data_at(self, m: mujoco.MjModel, state: np.ndarray) -> mujoco.MjData:
        d = mujoco.MjData(m)
        mujoco.mj_setState(m, d, state, STATE_SPEC)
        mujoco.mj_kinematics(m, d)
        return d

    def _depth_images(self, scenes, states) -> np.ndarray:
        n = len(self.ray_dirs)
        out = []
        for m, s in zip(self.models(scenes), states):
            d = self._data_at(m, s)
            geomid, dist = np.zeros(n, np.int32), np.zeros(n)
            mujoco.mj_multiRay(m, d, self.ray_origin, self.ray_dirs.ravel().copy(),
                               np.array(camera.GEOMGROUP, np.uint8), 1, -1, geomid, dist, None,
                               n, self.cfg.camera.max_depth_m * 10)
            out.append(camera.depth_from_distance(dist, self.ray_dirs, self.cfg.camera))
        return np.stack(out)

    def host_data(self, scene: SceneParams, state: np.ndarray) -> tuple:
        """(C model, data at `state` with its kinematics) of one scene, on the host: for
        pictures and diagnosis."""
        (m,) = self.models(jax.tree.map(lambda x: np.asarray(x)[None], scene))
        return m, self._data_at(m, np.asarray(state, np.float64))

    def host_drag(self, scene: SceneParams, state: np.ndarray) -> np.ndarray:
        """(K,) each sheet's drag in `state` of one scene, on the host."""
        m, _ = self.host_data(scene, state)
        return self._drag(m, np.asarray(state, np.float64)[None])[0]

    def trajectory(self, scene: SceneParams, state: np.ndarray, ctrls: np.ndarray) -> np.ndarray:
        """(T, nstate) every state of one rollout of `ctrls` from `state`, on the host: for
        pictures and diagnosis (flipbot_jax/env/render.py)."""
        scenes = jax.tree.map(lambda x: np.asarray(x)[None], scene)
        (m,) = self.models(scenes)
        with self._lock:
            traj, _ = mj_rollout.rollout([m], self._datas[:1], np.asarray(state, np.float64)[None],
                                         np.asarray(ctrls, np.float64)[None])
        return traj[0]
