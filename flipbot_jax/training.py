"""Training: typed config with presets, the jitted training unit, the logging loop.

One iteration = the current policy makes a batch of parallel attempts (swipe + act), the
transitions go into the on-device replay buffer, then G gradient steps (`lax.scan`). On the
MJX backend all of that is one compiled function; on the C MuJoCo backend (CPU preset) the
physics runs in C between two compiled learner functions. The Python loop logs, evaluates
and checkpoints.
"""

from __future__ import annotations

import concurrent.futures
import csv
import dataclasses
import json
import math
import time
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from flipbot_jax import checkpoint as ckpt_lib
from flipbot_jax import replay
from flipbot_jax.env import EnvConfig, PaperStackEnv, SceneDistribution
from flipbot_jax.outcome import MODES
from flipbot_jax.sac import SAC, SACConfig
from flipbot_jax.sim import PHYSICS_VARIANTS, SimConfig, physics_variant

BACKENDS = ("mjx", "c")


class TrainingDiverged(RuntimeError):
    """A loss or a parameter became non-finite; no checkpoint was written for it."""


@dataclasses.dataclass(frozen=True)
class TrainConfig:
    backend: str = "c"
    num_envs: int = 16                 # parallel attempts per iteration
    iterations: int = 300
    gradient_steps: int = 16           # G per iteration
    learning_starts: int = 64          # attempts with uniform random actions first
    buffer_size: int = 10_000
    seed: int = 0
    checkpoint_every: int = 25
    keep_checkpoints: int = 3
    eval_attempts: int = 64
    solver_iterations: int | None = None   # override the MJCF's Newton iterations (16)
    physics_variant: str = "default"   # a name in sim.PHYSICS_VARIANTS (sim.physics_variant)
    max_minutes: float | None = None   # stop (and checkpoint) when the wall-clock budget is spent
    sac: SACConfig = SACConfig()
    scenes: SceneDistribution = SceneDistribution(
        scenarios=("book",), papers=("printer",), tilts_deg=(0.0,))

    def __post_init__(self):
        if self.backend not in BACKENDS:
            raise ValueError(f"train field 'backend' must be one of {BACKENDS}, got {self.backend!r}")
        for name in ("num_envs", "iterations", "gradient_steps", "buffer_size",
                     "checkpoint_every", "keep_checkpoints", "eval_attempts"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ValueError(f"train field '{name}' must be a positive integer, got {v!r}")
        if not isinstance(self.learning_starts, int) or self.learning_starts < 0:
            raise ValueError("train field 'learning_starts' must be a non-negative integer")
        if self.buffer_size < self.sac.batch_size:
            raise ValueError(f"train field 'buffer_size' ({self.buffer_size}) is smaller than "
                             f"sac.batch_size ({self.sac.batch_size})")
        if self.physics_variant not in PHYSICS_VARIANTS:
            raise ValueError(f"train field 'physics_variant' must be one of {PHYSICS_VARIANTS}, "
                             f"got {self.physics_variant!r}")
        if self.max_minutes is not None and not self.max_minutes > 0:
            raise ValueError("train field 'max_minutes' must be positive")

    def check_devices(self, n_devices: int) -> None:
        if self.backend == "mjx" and self.num_envs % n_devices:
            raise ValueError(f"train field 'num_envs' ({self.num_envs}) is not divisible by the "
                             f"{n_devices} devices")

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> "TrainConfig":
        """Build from nested dicts; unknown keys raise, naming the key."""
        d = dict(d)
        sub = {"sac": SACConfig, "scenes": SceneDistribution}
        kw = {}
        names = {f.name for f in dataclasses.fields(cls)}
        for k, v in d.items():
            if k not in names:
                raise ValueError(f"unknown train config key '{k}'")
            if k in sub:
                fields = {f.name for f in dataclasses.fields(sub[k])}
                bad = sorted(set(v) - fields)
                if bad:
                    raise ValueError(f"unknown {k} config key '{bad[0]}'")
                v = {kk: tuple(vv) if isinstance(vv, list) else vv for kk, vv in v.items()}
                v = sub[k](**v)
            kw[k] = v
        return cls(**kw)


PRESETS = {
    # the README's main job: C MuJoCo physics on every CPU core, learner in JAX
    "cpu": TrainConfig(backend="c", num_envs=16, iterations=300, gradient_steps=16,
                       learning_starts=64, max_minutes=13.0),
    # the full run on one accelerator: MJX physics and learner in one compiled iteration;
    # 256 gradient steps cost little beside 1,024 attempts and reach 90% in 4 iterations
    "gpu": TrainConfig(backend="mjx", num_envs=1024, iterations=60, gradient_steps=256,
                       learning_starts=1024, buffer_size=100_000,
                       sac=SACConfig(batch_size=256)),
    # tests: a handful of attempts
    "tiny": TrainConfig(backend="c", num_envs=4, iterations=3, gradient_steps=2,
                        learning_starts=4, buffer_size=64, checkpoint_every=2, eval_attempts=8,
                        sac=SACConfig(batch_size=8, hidden=(32, 32), latent=16)),
}


def with_overrides(cfg: TrainConfig, overrides: dict) -> TrainConfig:
    """Apply dotted overrides like {'sac.learning_rate': 1e-3}; unknown keys raise."""
    d = cfg.to_dict()
    for key, value in overrides.items():
        parts = key.split(".")
        node = d
        for p in parts[:-1]:
            if p not in node or not isinstance(node[p], dict):
                raise ValueError(f"unknown train config key '{key}'")
            node = node[p]
        if parts[-1] not in node:
            raise ValueError(f"unknown train config key '{key}'")
        node[parts[-1]] = value
    return TrainConfig.from_dict(d)


def sim_config(cfg: TrainConfig) -> SimConfig:
    return physics_variant(cfg.physics_variant).with_solver(cfg.solver_iterations)


# --- the training units ---------------------------------------------------------------------

class Trainer:
    """Builds the env and learner for a config and exposes the compiled training units."""

    def __init__(self, cfg: TrainConfig):
        self.cfg = cfg
        env_cfg = EnvConfig(sim=sim_config(cfg), scenes=cfg.scenes)
        res = env_cfg.sim.camera.resolution
        replay.check_fits(cfg.buffer_size, 1, (res, res), replay.device_bytes_limit())
        self.sac = SAC(cfg.sac, (res, res))
        if cfg.backend == "mjx":
            self.env = PaperStackEnv(env_cfg)
            self._iteration = jax.jit(self._mjx_iteration)
            self._reset = jax.jit(self._reset_fn)
            self._iteration_ahead = None   # a Future of the compiled iteration (compile_ahead)
        else:
            from flipbot_jax.cenv import CPaperStackEnv

            self.env = CPaperStackEnv(env_cfg)
            self._act = jax.jit(self._choose_action)
            self._learn = jax.jit(self._learn_step)

    def compile_ahead(self, key: jax.Array) -> bool:
        """Start compiling the MJX training iteration in a background thread, so that it
        compiles while the caller's reset compiles and runs (both contain the swipe; XLA
        compiles outside the GIL). Only for the default hyperparameters on one local device,
        where the argument layout is known before the reset has run. Returns whether it
        started; `iteration` then waits for it."""
        if self.cfg.backend != "mjx" or jax.local_device_count() != 1:
            return False
        learner, env_state = jax.eval_shape(lambda k: self.init(k, shard=False), key)
        pool = concurrent.futures.ThreadPoolExecutor(1, thread_name_prefix="compile_ahead")
        self._iteration_ahead = pool.submit(
            lambda: self._iteration.lower(learner, env_state, 0, key).compile())
        pool.shutdown(wait=False)
        return True

    def init(self, key: jax.Array, hyper=None, shard: bool = True):
        """Learner and env state from one key; `hyper` (a sweep member's) defaults to the
        config's; `shard` splits the MJX environments over the local devices."""
        hyper = self.default_hyper() if hyper is None else hyper
        return (self.init_learner(key, hyper),
                self.init_env(key, hyper.property_noise, shard))

    def default_hyper(self):
        return self.sac.hyper(property_noise=self.cfg.scenes.property_noise)

    def init_learner(self, key: jax.Array, hyper):
        """The learner half of `init` (same key: the run's)."""
        k_learner, _ = jax.random.split(key)
        return self.sac.init(k_learner, self.cfg.buffer_size, hyper)

    def init_env(self, key: jax.Array, property_noise, shard: bool = True):
        """The environment half of `init` (same key: the run's)."""
        _, k_env = jax.random.split(key)
        if self.cfg.backend == "mjx":
            env_state = self._reset(k_env, property_noise)
            return shard_envs(env_state) if shard else env_state
        return self.env.reset(k_env, self.cfg.num_envs, property_noise)

    def _reset_fn(self, key, property_noise):
        return self.env.batch_reset(key, self.cfg.num_envs, property_noise)

    def _choose_action(self, learner, depth, ft, attempts, key):
        k_pol, k_rand = jax.random.split(key)
        pol = self.sac.act(learner, depth, ft, k_pol)
        rand = jax.random.uniform(k_rand, pol.shape, minval=-1.0, maxval=1.0)
        return jnp.where(attempts < self.cfg.learning_starts, rand, pol)

    def _learn_step(self, learner, depth, ft, action, reward, valid):
        learner = self.sac.observe(learner, depth, ft, action, reward, valid)
        zero = {k: jnp.float32(0) for k in ("critic_loss", "actor_loss", "temperature",
                                            "q_mean", "entropy")}
        ready = learner.buffer.size >= max(self.cfg.sac.batch_size, 1)
        learner, metrics = jax.lax.cond(
            ready, lambda s: self.sac.update_many(s, self.cfg.gradient_steps),
            lambda s: (s, zero), learner)
        return learner, metrics

    def _mjx_iteration(self, learner, env_state, attempts, key):
        obs = env_state.swipe.obs
        action = self._choose_action(learner, obs.depth, obs.ft, attempts, key)
        env_state, info = self.env.batch_step(env_state, action, learner.hyper.property_noise)
        learner, metrics = self._learn_step(learner, obs.depth, obs.ft, action, info.reward,
                                            ~info.diverged)
        return learner, env_state, info, metrics

    def iteration(self, learner, env_state, attempts: int, key):
        """One training iteration; returns new states, the step info (NumPy) and metrics."""
        if self.cfg.backend == "mjx":
            if self._iteration_ahead is not None:   # the ahead-of-time compiled iteration
                self._iteration = self._iteration_ahead.result()
                self._iteration_ahead = None
            learner, env_state, info, metrics = self._iteration(learner, env_state, attempts, key)
        else:
            obs = env_state.obs
            action = self._act(learner, obs["depth"], obs["ft"], attempts, key)
            env_state, info = self.env.step(env_state, np.asarray(action),
                                            learner.hyper.property_noise)
            learner, metrics = self._learn(learner, obs["depth"], obs["ft"], action,
                                           jnp.asarray(info.reward), jnp.asarray(~info.diverged))
        info = jax.tree.map(np.asarray, info)
        return learner, env_state, info, {k: float(v) for k, v in metrics.items()}


def shard_envs(env_state):
    """Split the environments' leading axis over the local devices (the learner stays
    replicated; jit partitions the physics accordingly)."""
    devices = jax.local_devices()
    if len(devices) == 1:
        return env_state
    from jax.sharding import Mesh, NamedSharding, PartitionSpec

    mesh = Mesh(np.array(devices), ("envs",))
    return jax.device_put(env_state, NamedSharding(mesh, PartitionSpec("envs")))


def tree_is_finite(tree) -> bool:
    leaves = [x for x in jax.tree.leaves(tree) if jnp.issubdtype(jnp.asarray(x).dtype, jnp.floating)]
    return all(bool(jnp.isfinite(x).all()) for x in leaves)


# --- the loop -------------------------------------------------------------------------------

METRIC_FIELDS = ("iteration", "attempts", "success_rate", "robot_hours", "wall_s",
                 "attempts_per_s", "critic_loss", "actor_loss", "temperature", "q_mean",
                 "entropy", "diverged") + tuple(f"mode_{m}" for m in MODES)


def train(cfg: TrainConfig, out: Path, resume: bool = False, progress: bool = True,
          export: bool = True, final_eval: bool = True, compile_ahead: bool = True) -> dict:
    """Run (or resume) training into `out`; returns a summary dict."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    t_init = time.time()
    cfg.check_devices(jax.local_device_count())
    trainer = Trainer(cfg)
    manager = ckpt_lib.manager(out / "checkpoints", cfg.keep_checkpoints)
    key = jax.random.PRNGKey(cfg.seed)
    if compile_ahead and not resume:   # a restored state's layout is known only once read
        trainer.compile_ahead(key)
    learner, env_state = trainer.init(key)
    start_it, attempts, robot_s, wall_offset = 0, 0, 0.0, 0.0
    if resume:
        restored = ckpt_lib.restore_latest(manager, learner, env_state, cfg)
        if restored is None:
            raise ValueError(f"--resume: no finished checkpoint under {out / 'checkpoints'}")
        learner, env_saved, counters = restored
        env_state = trainer.env.restore(env_saved) if cfg.backend == "c" else env_saved
        start_it, attempts = counters["iteration"], counters["attempts"]
        robot_s, wall_offset = counters["robot_s"], counters["wall_s"]
    init_s = time.time() - t_init
    metrics_path = out / "metrics.csv"
    rows = _read_rows(metrics_path, start_it) if resume else []
    writer = _tensorboard(out)
    bar = _progress(cfg.iterations, start_it, progress)
    t0 = time.time() - wall_offset
    it = start_it
    for it in range(start_it, cfg.iterations):
        it_key = jax.random.fold_in(key, it)
        t_it = time.time()
        learner, env_state, info, m = trainer.iteration(learner, env_state, attempts, it_key)
        if not all(math.isfinite(v) for v in m.values()) or not tree_is_finite(
                (learner.actor_params, learner.critic_params, learner.log_temperature)):
            raise TrainingDiverged(
                f"non-finite loss or parameters at iteration {it}: {m}; the last good "
                f"checkpoint is kept under {out / 'checkpoints'}")
        n = len(info.reward)
        attempts += n
        robot_s += float(info.duration_s.sum())
        row = dict(iteration=it + 1, attempts=attempts, success_rate=float(info.reward.mean()),
                   robot_hours=robot_s / 3600.0, wall_s=time.time() - t0,
                   attempts_per_s=n / max(time.time() - t_it, 1e-9),
                   diverged=int(info.diverged.sum()), **m,
                   **{f"mode_{name}": float((info.mode == i).mean()) for i, name in enumerate(MODES)})
        rows.append(row)
        _write_rows(metrics_path, rows)
        if writer is not None:
            for k, v in row.items():
                writer.add_scalar(k, v, attempts)
        if bar is not None:
            bar.set_postfix(success=f"{row['success_rate']:.2f}", q_loss=f"{m['critic_loss']:.3f}",
                            att_s=f"{row['attempts_per_s']:.0f}")
            bar.update(1)
        last = it + 1 == cfg.iterations
        out_of_time = cfg.max_minutes is not None and row["wall_s"] > 60 * cfg.max_minutes
        if (it + 1) % cfg.checkpoint_every == 0 or last or out_of_time:
            ckpt_lib.save(manager, it + 1, learner, env_state, cfg,
                          dict(iteration=it + 1, attempts=attempts, robot_s=robot_s,
                               wall_s=row["wall_s"]))
        if out_of_time:
            break
    if bar is not None:
        bar.close()
    if writer is not None:
        writer.close()
    plot_learning_curve(rows, out / "learning_curve.png")
    summary = dict(iterations=len(rows), attempts=attempts, robot_hours=robot_s / 3600.0,
                   init_s=init_s,
                   wall_s=rows[-1]["wall_s"] if rows else 0.0,
                   final_success_rate=float(np.mean([r["success_rate"] for r in rows[-5:]]))
                   if rows else 0.0)
    write_json(out / "summary.json", summary)   # kept if an evaluation dies
    if final_eval:
        k_eval = jax.random.fold_in(key, 10**6)
        summary["eval_success_rate"] = evaluate(trainer, learner, k_eval)
        write_json(out / "summary.json", summary)
        reference = book_printer_0(cfg.scenes)
        summary["eval_book_printer_0_success_rate"] = (
            summary["eval_success_rate"] if reference == cfg.scenes
            else evaluate(Trainer(dataclasses.replace(cfg, scenes=reference)), learner, k_eval))
        write_json(out / "summary.json", summary)
    if export:
        from flipbot_jax.export import export_policy

        export_policy(trainer.sac, learner, cfg, out / "export")
    return summary


def book_printer_0(scenes: SceneDistribution) -> SceneDistribution:
    """The reference scene of the training targets (book, printer paper of nominal weight,
    0 deg), with the distribution's own noise and page count."""
    return dataclasses.replace(scenes, scenarios=("book",), papers=("printer",),
                               tilts_deg=(0.0,), weight_range=(1.0, 1.0))


def evaluate(trainer: Trainer, learner, key, attempts: int | None = None) -> float:
    """Success rate of the deterministic policy on fresh stacks of the trainer's scenes."""
    n = attempts or trainer.cfg.eval_attempts
    batch = min(n, trainer.cfg.num_envs * 4)
    act = jax.jit(lambda d, f: trainer.sac.act(learner, d, f, None, deterministic=True))
    if trainer.cfg.backend == "mjx":   # compiled once, not once per batch of attempts
        reset = jax.jit(lambda k: trainer.env.batch_reset(k, batch))
        step = jax.jit(trainer.env.batch_step)
    succ, done = 0.0, 0
    while done < n:
        key, k = jax.random.split(key)
        if trainer.cfg.backend == "mjx":
            es = reset(k)
            _, info = step(es, act(es.swipe.obs.depth, es.swipe.obs.ft))
        else:
            es = trainer.env.reset(k, batch)
            _, info = trainer.env.step(es, np.asarray(act(es.obs["depth"], es.obs["ft"])))
        succ += float(np.sum(info.reward))
        done += batch
    return succ / done


# --- outputs --------------------------------------------------------------------------------

def write_json(path: Path, obj) -> None:
    """Write JSON through a temporary file, so a crash never leaves half a file."""
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps(obj, indent=1))
    tmp.replace(path)


def _write_rows(path: Path, rows: list[dict]) -> None:
    tmp = path.with_suffix(".tmp")
    with tmp.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=METRIC_FIELDS)
        w.writeheader()
        for r in rows:
            w.writerow({k: r.get(k, "") for k in METRIC_FIELDS})
    tmp.replace(path)


def _read_rows(path: Path, upto: int) -> list[dict]:
    if not path.exists():
        return []
    with path.open() as f:
        rows = [{k: _number(v) for k, v in r.items() if v != ""} for r in csv.DictReader(f)]
    return [r for r in rows if r["iteration"] <= upto]


def _number(text: str) -> int | float:
    """A CSV cell as it was written: counts stay integers, so a resumed run's rows read as a
    straight run's."""
    try:
        return int(text)
    except ValueError:
        return float(text)


def _tensorboard(out: Path):
    try:
        from tensorboardX import SummaryWriter
    except ImportError:
        return None
    return SummaryWriter(str(out / "tensorboard"))


def _progress(total: int, start: int, enabled: bool):
    if not enabled:
        return None
    from tqdm import tqdm

    return tqdm(total=total, initial=start, desc="train", unit="it")


def plot_learning_curve(rows: list[dict], path: Path) -> None:
    """Success rate against attempts, simulated robot hours and wall-clock (Fig. 4b)."""
    if not rows:
        return
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    sr = np.array([r["success_rate"] for r in rows])
    k = max(1, len(sr) // 20)
    smooth = np.convolve(sr, np.ones(k) / k, mode="valid")
    fig, axes = plt.subplots(1, 3, figsize=(13, 3.6), sharey=True)
    for ax, key, label in zip(axes, ("attempts", "robot_hours", "wall_s"),
                              ("attempts", "simulated robot hours", "wall-clock (s)")):
        x = np.array([r[key] for r in rows])
        ax.plot(x, sr, alpha=0.3, color="tab:blue")
        ax.plot(x[k - 1:], smooth, color="tab:blue")
        ax.set_xlabel(label)
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("success rate (training batch)")
    axes[0].set_ylim(0, 1)
    fig.suptitle("Flipbot learning curve")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
