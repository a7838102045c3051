"""The MJX simulator of one environment: scene model, rollouts, depth, outcome.

Functions here are pure and act on one environment; callers vmap them (env.py) and jit.
"""

from __future__ import annotations

import dataclasses
from typing import NamedTuple

import jax
import jax.numpy as jnp
from jax import monitoring
import mujoco
import numpy as np
from mujoco import mjx

from flipbot_jax import cpu_linalg
from flipbot_jax import depth as depth_lib
from flipbot_jax import mjcf, outcome, schedule
from flipbot_jax.scene import PhysicsConfig, SceneMapper, SceneParams

# batched Cholesky on the CPU, without jaxlib 0.10's thread-pool deadlock (cpu_linalg.py)
cpu_linalg.install()


@dataclasses.dataclass(frozen=True)
class SimConfig:
    """Static configuration of the simulator (structure, mapping, motion, camera)."""

    geometry: mjcf.StackGeometry = mjcf.StackGeometry()
    physics: PhysicsConfig = PhysicsConfig()
    motion: schedule.MotionConfig = schedule.MotionConfig()
    camera: depth_lib.DepthCamera = depth_lib.DepthCamera()
    robot_overhead_s: float = 10.8   # perception, approach and flip motion of the real robot
    # MJX implementation: "jax" (MJX's JAX pipeline) or "warp" (MuJoCo Warp kernels behind
    # the same mjx API; needs the warp-lang package). Warp allocates contacts for a whole
    # batch at once, so it is told the largest batch it will step.
    impl: str = "jax"
    warp_max_batch: int = 4096
    warp_contacts_per_env: int = 128   # the default model peaks at about 85
    warp_constraints_per_env: int = 640
    # which of Warp's determinism guarantees hold (WARP_DETERMINISM): "all" (the default: the
    # issue asks identical inputs to give identical outcomes), "order" (stable contact order
    # and canonical constraint rows, atomic sums in any order) or "none" (Warp's fastest);
    # the last two exist to measure what determinism costs (BENCHMARKS.md)
    warp_determinism: str = "all"
    # how Warp's CUDA graphs are captured (WARP_GRAPH_MODES): "default" is MJX's choice for
    # the device (on a GPU Warp captures a graph and replays it for the same buffer
    # addresses); the staged modes copy through fixed buffers, so one graph serves any address
    warp_graph_mode: str = "default"
    # graphs Warp keeps per call site, each for the buffer addresses it was captured with
    # (Warp's own 32): a scan's step can cycle through more address sets than that, and each
    # miss records every launch of the step again from Python; more graphs hold more GPU
    # memory, and keeping 4,096 ran a 16,384 batch out of memory (BENCHMARKS.md)
    warp_graph_cache: int = 32   # at least Warp's own; the largest asked for holds process-wide
    # how the swipe's program is laid out (SWIPE_PROGRAMS): "one_scan" (settle and touch in
    # one scan, the look a conditional at the settle's end: the step is compiled once),
    # "two_rollouts" (settle, look, touch: no conditional inside a scan, and each rollout sums
    # its F/T window in its carry, which made Warp's swipe 2.2x faster on a GPU) or "auto",
    # which is two_rollouts on Warp and one_scan on the JAX pipeline. On Warp both give the same
    # physics; the JAX pipeline's float32 state depends on how its program is compiled
    # (BENCHMARKS.md, "Two things the GPU compiler did to Warp's step")
    swipe_program: str = "auto"

    def __post_init__(self):
        if self.impl not in IMPLS:
            raise ValueError(f"sim field 'impl' must be one of {IMPLS}, got {self.impl!r}")
        for name, least in (("warp_max_batch", 1), ("warp_contacts_per_env", 1),
                            ("warp_constraints_per_env", 1),
                            ("warp_graph_cache", WARP_OWN_GRAPH_CACHE)):
            v = getattr(self, name)
            if not isinstance(v, int) or isinstance(v, bool) or v < least:
                need = ("a positive integer" if least == 1
                        else f"an integer >= {least} (Warp's own)")
                raise ValueError(f"sim field '{name}' must be {need}, got {v!r}")
        if self.warp_determinism not in WARP_DETERMINISM:
            raise ValueError(f"sim field 'warp_determinism' must be one of "
                             f"{tuple(WARP_DETERMINISM)}, got {self.warp_determinism!r}")
        if self.warp_graph_mode not in WARP_GRAPH_MODES:
            raise ValueError(f"sim field 'warp_graph_mode' must be one of {WARP_GRAPH_MODES}, "
                             f"got {self.warp_graph_mode!r}")
        if self.swipe_program not in SWIPE_PROGRAMS:
            raise ValueError(f"sim field 'swipe_program' must be one of {SWIPE_PROGRAMS}, "
                             f"got {self.swipe_program!r}")

    @property
    def swipe_in_two_rollouts(self) -> bool:
        """Whether the swipe runs as two rollouts around its look (see `swipe_program`)."""
        if self.swipe_program == "auto":
            return self.impl == "warp"
        return self.swipe_program == "two_rollouts"

    def with_solver(self, iterations: int | None = None, ls_iterations: int | None = None,
                    solver: str | None = None) -> "SimConfig":
        """The same simulator with another solver iteration / line-search count or solver
        ("Newton" or "CG"; None keeps the model's); the setting is written into the MJCF, so C
        MuJoCo and MJX share it."""
        solver = {k: v for k, v in (("solver_iterations", iterations),
                                    ("ls_iterations", ls_iterations),
                                    ("solver", solver)) if v is not None}
        if not solver:
            return self
        return dataclasses.replace(self, geometry=dataclasses.replace(self.geometry, **solver))


PHYSICS_VARIANTS = ("default", "paper_blind_finger", "capsule_contacts", "ft_contact",
                    "thin_capsules", "coulomb", "cg")
IMPLS = ("jax", "warp")
# Warp's determinism guarantees kept by each setting of SimConfig.warp_determinism
WARP_DETERMINISM = {"all": ("CONTACTS", "CONSTRAINT", "ATOMICS"),
                    "order": ("CONTACTS", "CONSTRAINT"), "none": ()}
# CUDA graph capture of Warp's calls: MJX's default for the device, or a named
# warp.JaxCallableGraphMode
WARP_GRAPH_MODES = ("default", "warp", "warp_staged", "warp_staged_ex", "none")
WARP_OWN_GRAPH_CACHE = 32   # graphs a Warp call site keeps unless told otherwise
SWIPE_PROGRAMS = ("auto", "one_scan", "two_rollouts")
# the finger and F/T of the model until 2026-12-22: the finger's friction 1.2 on every paper,
# the F/T the mean of the last 10 readings (physics_variant "paper_blind_finger")
PAPER_BLIND_FINGER = dict(physics=dict(pad_friction_follows_paper=False),
                          motion=dict(ft_average_steps=10))
# the model before the contact points (2026-12-19) and the 7-link sheets (2026-12-22), which
# the variants measured on it keep, with the paper-blind finger (physics_variant)
CAPSULE_CONTACT_MODEL = dict(interface_contacts="capsule", n_links=6)


def _default_with(geometry=None, physics=None, motion=None) -> SimConfig:
    """The default simulator with some fields of its geometry, physics and motion replaced."""
    cfg = SimConfig()
    return dataclasses.replace(
        cfg, geometry=dataclasses.replace(cfg.geometry, **(geometry or {})),
        physics=dataclasses.replace(cfg.physics, **(physics or {})),
        motion=dataclasses.replace(cfg.motion, **(motion or {})))


def _paper_blind_with(geometry=None, physics=None, motion=None) -> SimConfig:
    """The paper-blind finger (`PAPER_BLIND_FINGER`) with some fields replaced."""
    base = PAPER_BLIND_FINGER
    return _default_with(geometry=geometry, physics={**base["physics"], **(physics or {})},
                         motion={**base["motion"], **(motion or {})})


def physics_variant(name: str) -> SimConfig:
    """The simulator of a named physics variant.

    default: the model as documented in the README.
    paper_blind_finger: the default until 2026-12-22 (README, "The swipe's F/T tells the
      papers apart"): the finger's friction 1.2 on every paper, and the F/T the mean of the
      last 10 readings of the hold, when the pad has come to rest on the sheet; its F/T tells
      no two papers apart. Printer paper's physics is the same as the default's.
      capsule_contacts, thin_capsules and coulomb keep this finger; ft_contact has the
      default's.
    capsule_contacts: the default model before 2026-12-19: each sheet touches the beds below
      with its thin link capsules, to which C MuJoCo gives two or more contacts when they lie
      within 1e-4 rad of parallel and MJX one (README, "Contact points"). The variants below
      were measured on it and keep it. It and they keep the 6 links per sheet of the default
      before 2026-12-22 too (README, "Seven links per sheet"), so that their figures stand.
    ft_contact: a swipe whose F/T tells the papers apart (README, "Until 2026-12-22 the
      swipe's F/T did not tell the papers apart"): elliptic friction cones; soft friction
      (solreffriction 0.02 s, 10x the normal time constant) at the sheet and block contacts,
      so that the second sheet stays put; the default's finger (its friction follows the
      paper's static friction, 30 readings averaged); the finger dwells 150 steps pressed
      before the rub, and the F/T is centred on the rub. Not the default: its printer
      band is much wider, one fixed action singulates on all nine book scenes, and MJX takes
      about 1.9x the default's time per attempt (RESULTS.md).
    thin_capsules: the stack before the beds (README, "Sheet contacts"): each sheet lies on the
      thin capsules of the one below, which the pad can press through until their axes cross;
      kept to compare against.
    coulomb: friction close to Coulomb's (impratio 10: MuJoCo's friction regulariser 10x
      stiffer than the normal one, so that interfaces creep far less below the friction limit),
      and every sheet interface at the paper's static friction, the top one included, so that
      the physics rather than the mapping decides which interface slips. It took a second
      sheet at deep presses, more often at steeper tilt, in C MuJoCo 4.0.1 (since 4.2 it takes
      none on printer paper's grid at 0 or 60 deg); MJX float32 (CPU) missed
      those takes, C needs 24 / 12 solver iterations to converge, and both run at about 0.65x
      the default's speed (README, "Near-Coulomb friction takes a second sheet").
    cg: the default model solved by MuJoCo's conjugate-gradient solver instead of Newton's
      method, at the same iteration counts unless given (`SimConfig.with_solver`): no Hessian to
      build and factor per iteration, so each is cheaper. Measured, no gain: at 16 / 10 MJX
      gives C's outcomes on 31% of the coarse book grid and runs no faster, at 100 / 10 on 86%
      at 3.9x the time (BENCHMARKS.md, "The conjugate-gradient solver").
    """
    if name == "default":
        return SimConfig()
    if name == "paper_blind_finger":
        return _paper_blind_with()
    if name == "capsule_contacts":
        return _paper_blind_with(geometry=CAPSULE_CONTACT_MODEL)
    if name == "ft_contact":
        return _default_with(
            geometry=dict(CAPSULE_CONTACT_MODEL, cone="elliptic",
                          interface_solreffriction="0.02 1"),
            motion=dict(dwell_steps=150, ft_during_rub=True))
    if name == "thin_capsules":
        return _paper_blind_with(geometry=dict(CAPSULE_CONTACT_MODEL, bed_radius_m=0.0))
    if name == "cg":
        return _default_with(geometry=dict(solver="CG"))
    if name == "coulomb":
        return _paper_blind_with(geometry=dict(CAPSULE_CONTACT_MODEL, impratio=10.0),
                                 physics=dict(top_interface_friction_ratio=1.0))
    raise ValueError(f"unknown physics variant {name!r}; expected one of {PHYSICS_VARIANTS}")


def _warp_model(mj_model: mujoco.MjModel, determinism: str, graph_mode: str) -> mjx.Model:
    """The MuJoCo Warp model, warning on contact and constraint overflow only (the JAX
    pipeline stops at its iteration counts silently too), by default in Warp's deterministic
    mode (stable contact order, canonical constraint rows, order-invariant atomic sums):
    without it, Warp's GPU kernels gave identical inputs of one batch different outcomes
    (BENCHMARKS.md). `determinism` names the guarantees kept (WARP_DETERMINISM), `graph_mode`
    how its CUDA graphs are captured (WARP_GRAPH_MODES)."""
    try:
        import warp
    except ImportError as e:
        raise ImportError("sim field 'impl' is 'warp', which needs the warp-lang package: "
                          "pip install -e '.[warp]'") from e
    from mujoco.mjx.third_party.mujoco_warp import DeterminismType, OverflowType

    mode = None if graph_mode == "default" else warp.JaxCallableGraphMode[graph_mode.upper()]
    m = mjx.put_model(mj_model, impl="warp", graph_mode=mode)
    quiet = int(OverflowType.ITERATIONS) | int(OverflowType.LS_ITERATIONS)
    opt = m.opt
    return m.replace(opt=opt.replace(_impl=opt._impl.replace(
        warn_overflow=opt._impl.warn_overflow & ~quiet,
        deterministic=sum(int(DeterminismType[g]) for g in WARP_DETERMINISM[determinism]))))


def warp_call_sites() -> list:
    """Warp's JAX call sites registered so far (each keeps its captured CUDA graphs); empty
    where Warp's registry, which is private, is not found."""
    try:
        from warp._src.jax.ffi import _FFI_CALLABLE_REGISTRY as registry
    except ImportError:
        return []
    return list(registry.values())


def keep_warp_graphs(limit: int) -> None:
    """Let every Warp call site registered so far keep at least `limit` captured graphs.

    Warp replays a captured CUDA graph only for the buffer addresses it was captured with
    and keeps 32 per call site; a scan's step can cycle through more address sets than that,
    and each miss records all the step's launches again from Python (BENCHMARKS.md). Call
    sites are registered while a program is traced and batched (a scan's body is batched
    after it was traced), so this runs after every program is lowered, before it first runs
    (`_keep_warp_graphs_after_lowering`). Without Warp's registry the step still runs, at
    Warp's own limit."""
    for call_site in warp_call_sites():
        kept = call_site.graph_cache_max
        if kept is not None and kept < limit:
            call_site.graph_cache_max = limit


_GRAPHS_KEPT = {"limit": 0}   # the largest limit asked for; 0 until the listener is added
_LOWERED_EVENT = "/jax/core/compile/jaxpr_to_mlir_module_duration"


def _keep_warp_graphs_after_lowering(limit: int) -> None:
    """From now on, after each program is lowered, its Warp call sites keep `limit` graphs
    (the largest limit any simulator asked for)."""
    if _GRAPHS_KEPT["limit"] == 0:
        def on_event(event, duration_s, **kwargs):
            if event == _LOWERED_EVENT:
                keep_warp_graphs(_GRAPHS_KEPT["limit"])

        monitoring.register_event_duration_secs_listener(on_event)
    _GRAPHS_KEPT["limit"] = max(_GRAPHS_KEPT["limit"], limit)


class Rollout(NamedTuple):
    """What `Simulator.rollout` returns: the final data and a record of each step."""

    data: mjx.Data
    ft: jax.Array                  # (T, 6) F/T after each step (N, N*m, sensor frame), or
                                   # (6,) their mean over `ft_window` where one was given
    drag: jax.Array                # (T, K) each sheet's drag towards the spine (m)


# rays cast side by side in the depth crop (a divisor of its 3,600 keeps every chunk full)
RAY_CHUNK = 360


class Simulator:
    """Holds the compiled-in structure; every method is a pure function of its arguments."""

    def __init__(self, cfg: SimConfig = SimConfig()):
        self.cfg = cfg
        self.mj_model = mujoco.MjModel.from_xml_string(mjcf.build_xml(cfg.geometry))
        self.mapper = SceneMapper(self.mj_model, cfg.geometry, cfg.physics)
        self.base_model = (_warp_model(self.mj_model, cfg.warp_determinism, cfg.warp_graph_mode)
                           if cfg.impl == "warp" else mjx.put_model(self.mj_model, impl="jax"))
        if cfg.impl == "warp" and cfg.warp_graph_cache > WARP_OWN_GRAPH_CACHE:
            _keep_warp_graphs_after_lowering(cfg.warp_graph_cache)
        # geoms welded to the world: MuJoCo Warp places them once, in make_data, and never
        # again, so initial_data places them from the scene's geom_pos (table, box wall)
        static = self.mj_model.body_weldid[self.mj_model.geom_bodyid] == 0
        if np.any(self.mj_model.geom_bodyid[static] != 0):
            raise ValueError("geoms welded to the world must sit on the world body")
        self.static_geoms = np.nonzero(static)[0]
        self.ray_origin, self.ray_dirs = depth_lib.camera_rays(cfg.camera, cfg.geometry)
        jnt = lambda n: self.mj_model.jnt_qposadr[
            mujoco.mj_name2id(self.mj_model, mujoco.mjtObj.mjOBJ_JOINT, n)]
        self.wrist_qpos = int(jnt("wrist_x"))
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
        if self.cfg.impl == "warp":
            c = self.cfg
            d = mjx.make_data(self.mj_model, impl="warp",
                              naconmax=c.warp_max_batch * c.warp_contacts_per_env,
                              njmax=c.warp_constraints_per_env)
            g = jnp.asarray(self.static_geoms)
            d = d.replace(geom_xpos=d.geom_xpos.at[g].set(m.geom_pos[g]))
        else:
            d = mjx.make_data(m)
        qpos = d.qpos.at[self.wrist_qpos:self.wrist_qpos + 3].set(
            schedule.hover_pose(self.cfg.motion, jnp))
        return d.replace(qpos=qpos, ctrl=schedule.hover_pose(self.cfg.motion, jnp))

    # --- rollouts --------------------------------------------------------------------------
    def rollout(self, m: mjx.Model, d: mjx.Data, ctrls: jax.Array,
                ft_window: tuple[int, int] | None = None) -> Rollout:
        """Step through (T, 3) actuator targets, from `d` with the first of them.

        Each step's target reaches the step through the scan's carry (set at the end of the
        step before), not as the scan's slice of `ctrls`: XLA on a GPU hands a custom call
        such a slice in place, at another address on every step, and MuJoCo Warp, which
        replays a captured CUDA graph only for the addresses it was captured with, then
        recorded the step again at every one of an attempt's 360 steps (BENCHMARKS.md). The
        physics is the same either way.

        ft_window: [start, stop) steps whose F/T readings are summed in the scan's carry;
        `Rollout.ft` is then their (6,) mean. Without it every step's reading is recorded:
        on a GPU a Warp step whose reading a scan recorded cost 2.3x one whose reading it
        did not (BENCHMARKS.md). The physics is the same either way.
        """
        if ctrls.ndim != 2 or ctrls.shape[0] == 0:
            raise ValueError(f"rollout controls must be (T >= 1, nu), got shape {ctrls.shape}")
        n = ctrls.shape[0]
        following = jnp.concatenate([ctrls[1:], ctrls[-1:]])
        if ft_window is None:
            def body(d, c_next):
                d = mjx.step(m, d)
                return d.replace(ctrl=c_next), (d.sensordata[:6], self.drag(d.xpos))

            with jax.named_scope("physics_rollout"):
                d, (ft, drag) = jax.lax.scan(body, d.replace(ctrl=ctrls[0]), following)
            return Rollout(data=d, ft=ft, drag=drag)

        start, stop = ft_window
        if not 0 <= start < stop <= n:
            raise ValueError(f"rollout ft_window must be [start, stop) within its {n} steps, "
                             f"got {ft_window}")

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
        return Rollout(data=d, ft=ft_sum / (stop - start), drag=drag)

    def drag(self, xpos):
        """(K,) how far each sheet's outer link was dragged towards the spine (m)."""
        rest_x = (self.cfg.geometry.n_links - 1) * self.cfg.geometry.link_length_m
        return rest_x - xpos[self.sheet_bodies[:, -1], 0]

    def depth_image(self, m: mjx.Model, d: mjx.Data) -> jax.Array:
        """(res, res) z-depth in metres of the crop around the corner.

        The rays are cast RAY_CHUNK at a time: mjx.ray moves each ray into the frame of
        every geom, so casting all 3,600 at once held 2.85 MB per environment, and 32,768
        environments asked a GPU for 87 GiB (BENCHMARKS.md)."""
        cast = lambda v: mjx.ray(m, d, jnp.asarray(self.ray_origin), v, depth_lib.GEOMGROUP)[0]
        with jax.named_scope("depth_raycast"):
            dist = jax.lax.map(cast, jnp.asarray(self.ray_dirs), batch_size=RAY_CHUNK)
        return depth_lib.depth_from_distance(dist, jnp.asarray(self.ray_dirs), self.cfg.camera,
                                             jnp)

    def diverged(self, d: mjx.Data):
        return outcome.is_diverged(d.qpos, d.qvel, jnp)

    def outcome(self, drag_traj, close, diverged, present) -> outcome.Outcome:
        """Outcome from the sheets' drag at the end of the push and at the end of the hold.

        present: (K,) the sheets of the scene (the single scene's parked sheets never count).
        """
        c = self.cfg.motion
        keep = present & ~diverged
        push = jnp.where(keep, drag_traj[c.move_steps + c.flex_steps - 1], 0.0)
        final = jnp.where(keep, drag_traj[-1], 0.0)
        moved, mode = outcome.classify(final, push, close, diverged, c.drag_threshold_m, jnp)
        duration = self.cfg.robot_overhead_s + c.attempt_steps * self.cfg.geometry.timestep_s
        return outcome.Outcome(sheets_moved=moved, final_drag_m=final, push_drag_m=push,
                               mode=mode, diverged=diverged, duration_s=jnp.float32(duration))
