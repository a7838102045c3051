"""The same scene, swipe and attempt on C MuJoCo (float64), batched with `mujoco.rollout`.

This mirrors sim.py / swipe.py / attempt.py step for step (same MJCF, same scene mapping,
same control schedules) so the two physics can be compared, and it serves as a CPU backend.
"""

from __future__ import annotations

import os

import mujoco
import numpy as np
from mujoco import rollout

from flipbot_jax import depth as depth_lib
from flipbot_jax import mjcf, outcome, schedule
from flipbot_jax.scene import SceneMapper, SceneParams, apply_to_mjmodel
from flipbot_jax.sim import SimConfig

STATE_SPEC = mujoco.mjtState.mjSTATE_FULLPHYSICS


class CSimulator:
    """C MuJoCo twin of `Simulator`; batches run on `nthread` CPU threads."""

    def __init__(self, cfg: SimConfig = SimConfig(), nthread: int | None = None,
                 solver_iterations: int | None = None, ls_iterations: int | None = None):
        self.cfg = cfg
        self.mj_model = mujoco.MjModel.from_xml_string(mjcf.build_xml(cfg.geometry))
        if solver_iterations is not None:
            self.mj_model.opt.iterations = solver_iterations
        if ls_iterations is not None:
            self.mj_model.opt.ls_iterations = ls_iterations
        self.mapper = SceneMapper(self.mj_model, cfg.geometry, cfg.physics)
        self.nthread = nthread or os.cpu_count() or 1
        self.datas = [mujoco.MjData(self.mj_model) for _ in range(self.nthread)]
        self.ray_origin, self.ray_dirs = depth_lib.camera_rays(cfg.camera, cfg.geometry)
        self.wrist_qpos = int(self.mj_model.jnt_qposadr[self.mj_model.joint("wrist_x").id])
        self.sheet_bodies = self.mapper.ids["sheet_bodies"]
        self.nstate = mujoco.mj_stateSize(self.mj_model, STATE_SPEC)
        self._pool = None

    def scene_model(self, p: SceneParams) -> mujoco.MjModel:
        return apply_to_mjmodel(self.mj_model, self.mapper, p)

    def _data_at(self, m: mujoco.MjModel, state: np.ndarray) -> mujoco.MjData:
        d = mujoco.MjData(m)
        mujoco.mj_setState(m, d, state, STATE_SPEC)
        mujoco.mj_forward(m, d)
        return d

    def initial_state(self, m: mujoco.MjModel) -> np.ndarray:
        d = mujoco.MjData(m)
        d.qpos[self.wrist_qpos:self.wrist_qpos + 3] = schedule.hover_pose(self.cfg.motion)
        d.ctrl[:] = schedule.hover_pose(self.cfg.motion)
        mujoco.mj_forward(m, d)
        state = np.empty(self.nstate)
        mujoco.mj_getState(m, d, state, STATE_SPEC)
        return state

    def rollout(self, models: list, states: np.ndarray, ctrls: np.ndarray):
        """(n, nstate) initial states, (n, T, 3) controls -> (n, T, nstate), (n, T, nsensor)."""
        ctrls = np.ascontiguousarray(ctrls, dtype=np.float64)
        return rollout.rollout(models, self.datas, np.ascontiguousarray(states), ctrls)

    def drag(self, m: mujoco.MjModel, state: np.ndarray) -> np.ndarray:
        """(n_sheets,) how far each sheet's outer link was dragged towards the spine (m)."""
        d = mujoco.MjData(m)
        mujoco.mj_setState(m, d, state, STATE_SPEC)
        mujoco.mj_kinematics(m, d)
        g = self.cfg.geometry
        return (g.n_links - 1) * g.link_length_m - d.xpos[self.sheet_bodies[:, -1], 0]

    def depth_image(self, m: mujoco.MjModel, state: np.ndarray) -> np.ndarray:
        d = mujoco.MjData(m)
        mujoco.mj_setState(m, d, state, STATE_SPEC)
        mujoco.mj_kinematics(m, d)
        n = len(self.ray_dirs)
        geomid, dist = np.zeros(n, np.int32), np.zeros(n)
        mujoco.mj_multiRay(m, d, self.ray_origin, self.ray_dirs.ravel().copy(),
                           np.array(depth_lib.GEOMGROUP, np.uint8), 1, -1, geomid, dist, None, n,
                           self.cfg.camera.max_depth_m * 10)
        return depth_lib.depth_from_distance(dist, self.ray_dirs, self.cfg.camera)

    @staticmethod
    def _was_reset(traj: np.ndarray) -> np.ndarray:
        """(n,) C MuJoCo resets the data of an unstable simulation: its time jumps back."""
        t = traj[:, :, 0]
        return (np.diff(t, axis=1) < 0).any(axis=1)

    def diverged(self, m: mujoco.MjModel, state: np.ndarray) -> bool:
        nq, nv = m.nq, m.nv
        return bool(outcome.is_diverged(state[1:1 + nq], state[1 + nq:1 + nq + nv]))

    # --- the swipe and the attempt, batched over scenes ---------------------------------
    def swipe(self, scenes: list[SceneParams], rng: np.random.Generator):
        """Swipe in each scene: returns models, post-swipe states, obs dicts, end poses, diverged."""
        motion, cam = self.cfg.motion, self.cfg.camera
        models = [self.scene_model(p) for p in scenes]
        states = np.stack([self.initial_state(m) for m in models])
        settle = np.broadcast_to(schedule.settle_controls(motion),
                                 (len(scenes), motion.settle_steps, 3))
        traj, sens_free = self.rollout(models, states, settle)
        states = traj[:, -1]
        ctrls, ends, depths = [], [], []
        for m, p, s in zip(models, scenes, states):
            depth = self.depth_image(m, s)
            depth = depth + float(p.depth_noise_std_m) * rng.standard_normal(depth.shape)
            depth = depth_lib.read_out(depth, cam)
            surface = depth_lib.surface_estimate(depth, cam)
            c, end = schedule.swipe_controls(surface, self.cfg.geometry.pad_radius_m,
                                             np.asarray(p.pad_offset_m), motion)
            ctrls.append(c), ends.append(end), depths.append(depth)
        traj, sens = self.rollout(models, states, np.stack(ctrls))
        reset = self._was_reset(traj)
        states = traj[:, -1]
        scale = np.array([1.0, 1.0, 1.0, 0.1, 0.1, 0.1])
        start, stop = motion.ft_window()
        ft = sens[:, start:stop, :6].mean(axis=1)
        if motion.ft_tare:   # the free-air reading (gravity on the fingers) is zeroed
            ft = ft - sens_free[:, slice(*motion.tare_window()), :6].mean(axis=1)
        ft = ft + np.array([float(p.ft_noise_std) for p in scenes])[:, None] * scale * \
            rng.standard_normal(ft.shape)
        diverged = np.array([self.diverged(m, s) for m, s in zip(models, states)])
        diverged |= ~np.isfinite(ft).all(axis=1) | reset
        ft = np.where(diverged[:, None], 0.0, np.nan_to_num(ft))
        obs = dict(depth=np.stack(depths).astype(np.float32), ft=ft.astype(np.float32))
        return models, states, obs, np.stack(ends), diverged

    def every_action(self, scene: SceneParams, actions_si: np.ndarray,
                     rng: np.random.Generator):
        """One swipe in `scene`, then each of the (n, 4) actions (SI units) from its end
        state: the outcome per action and the swipe's observation dict."""
        models, states, obs, ends, _ = self.swipe([scene], rng)
        n = len(actions_si)
        out = self.attempt(models * n, [scene] * n, np.repeat(states, n, 0),
                           np.repeat(ends, n, 0), actions_si)
        return out, obs

    def crossed_sheet_contacts(self, m: mujoco.MjModel, state: np.ndarray, end_pose: np.ndarray,
                               action_si: np.ndarray) -> int:
        """Steps of one attempt in which two sheets' link capsules had crossed.

        The model is planar (x-z) and each link is a capsule along x. When the pad presses one
        link through the one below until their axes cross, their nearest-points normal is the
        cross product of the axes, along y: a contact that no longer holds the sheets apart,
        with a penetration of both radii, whose friction locks the two links together. On the
        thin-capsule stack (`bed_radius_m` 0) that happens; with beds it should not, and this
        checks it. Stepped one step at a time, for diagnosis (README, "Sheet contacts").
        """
        sheet_geoms = self.mapper.sheet_contact_geoms
        return sum(any((int(c.geom1), int(c.geom2)) in sheet_geoms and abs(c.frame[1]) > 0.5
                       for c in d.contact[:d.ncon])
                   for d in self.attempt_steps(m, state, end_pose, action_si))

    def attempt_steps(self, m: mujoco.MjModel, state: np.ndarray, end_pose: np.ndarray,
                      action_si: np.ndarray):
        """One attempt stepped one step at a time, for diagnosis: yields the data after each
        step (the same object, updated in place)."""
        d = self._data_at(m, state)
        for u in schedule.act_controls(end_pose, action_si, self.cfg.motion):
            d.ctrl[:] = u
            mujoco.mj_step(m, d)
            yield d

    def attempt(self, models: list, scenes: list[SceneParams], states: np.ndarray,
                end_poses: np.ndarray, actions_si: np.ndarray) -> outcome.Outcome:
        """Run (n, 4) actions (SI units) from the post-swipe states; outcome per attempt."""
        motion = self.cfg.motion
        ctrls = np.stack([schedule.act_controls(e, a, motion) for e, a in
                          zip(end_poses, actions_si)])
        traj, _ = self.rollout(models, states, ctrls)
        push_end = motion.move_steps + motion.flex_steps - 1
        finals, pushes, divs = [], [], []
        zero = np.zeros(self.cfg.geometry.n_sheets)
        for m, p, tr, reset in zip(models, scenes, traj, self._was_reset(traj)):
            div = self.diverged(m, tr[-1]) or bool(reset)
            present = self.mapper.present_sheets(p)
            finals.append(zero if div else np.where(present, self.drag(m, tr[-1]), 0.0))
            pushes.append(zero if div else np.where(present, self.drag(m, tr[push_end]), 0.0))
            divs.append(div)
        finals, pushes, divs = np.array(finals), np.array(pushes), np.array(divs)
        moved, mode = outcome.classify(finals, pushes, actions_si[:, 3], divs,
                                       motion.drag_threshold_m)
        duration = self.cfg.robot_overhead_s + motion.attempt_steps * self.cfg.geometry.timestep_s
        return outcome.Outcome(sheets_moved=moved, final_drag_m=finals, push_drag_m=pushes,
                               mode=mode, diverged=divs,
                               duration_s=np.full(len(models), duration))
