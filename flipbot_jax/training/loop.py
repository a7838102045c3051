"""The one training function: a group of members trained side by side, any physics backend.

One iteration = every member's current policy makes a batch of parallel attempts (swipe +
act), the transitions go into its on-device replay buffer, then G gradient steps (`lax.scan`).
The single-member iteration (`Trainer.member_iteration`) is written once; `vmap` runs the
members of a group together and `shard_map` spreads them over the devices (of every process
after `jax.distributed.initialize`). A single run is a group of one member, whose environments
are spread over the devices instead. Members differ only in traced values (seed, learning rate,
target entropy, randomisation width), so one compiled program serves them all. A member whose
loss or parameters go non-finite keeps its last finite learner and is reported as not ok.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
from flax import struct
from jax.sharding import Mesh, NamedSharding, PartitionSpec as P

from flipbot_jax.agents.sac import replay
from flipbot_jax.agents.sac.learner import SAC, LearnerState
from flipbot_jax.env.env import EnvState, PaperStackEnv
from flipbot_jax.env.outcome import MODES
from flipbot_jax.training.config import TrainConfig

STAT_FIELDS = ("success_rate", "robot_s", "diverged") + tuple(f"mode_{m}" for m in MODES)
METRIC_KEYS = ("critic_loss", "actor_loss", "temperature", "q_mean", "entropy")


@struct.dataclass
class TrainState:
    """Everything a member's training carries from one iteration to the next."""

    learner: LearnerState
    env: EnvState


def member_mesh(n_members: int, devices=None) -> Mesh:
    """Devices as a (members, envs) mesh: a group's members over the devices, or a single
    member's environments over them."""
    devices = np.array(jax.devices() if devices is None else devices)
    shape = (devices.size, 1) if n_members > 1 else (1, devices.size)
    return Mesh(devices.reshape(shape), ("members", "envs"))


class Trainer:
    """The env and learner of a config and the compiled programs of a group of members.

    `Trainer(cfg)` compiles afresh; `Trainer.shared(cfg)` returns the process's Trainer for
    the same programs (`TrainConfig.program_config`), compiled once: programs that call C
    MuJoCo on the host cannot enter JAX's persistent compilation cache. A trainer's config
    holds its programs' settings; the traced values of each member come with `init`."""

    _shared: dict = {}

    @classmethod
    def shared(cls, cfg: TrainConfig, n_members: int = 1, devices=None) -> "Trainer":
        devices = tuple(jax.devices() if devices is None else devices)
        key = (cfg.program_config(), n_members, devices)
        if key not in cls._shared:
            if len(cls._shared) >= 8:
                cls._shared.pop(next(iter(cls._shared)))
            cls._shared[key] = cls(cfg.program_config(), n_members, devices)
        return cls._shared[key]

    def __init__(self, cfg: TrainConfig, n_members: int = 1, devices=None):
        self.cfg = cfg
        res = cfg.sim.camera.resolution
        self.sac = SAC(cfg.sac, (res, res))
        self.mesh = member_mesh(n_members, devices)
        per_device = self.mesh.shape["members"]
        env_devices = self.mesh.shape["envs"]
        cfg.check_devices(env_devices)
        self.size = -(-n_members // per_device) * per_device   # padded with copies of the last
        self.local_envs = cfg.num_envs // env_devices
        # one call steps every local member's environments (vmapped together)
        self.env = PaperStackEnv(cfg.env_config()).sized(
            self.size // per_device * self.local_envs)
        replay.check_fits(cfg.buffer_size, self.size // per_device,
                          self.sac.stored_depth_shape, replay.device_bytes_limit())
        self.members = NamedSharding(self.mesh, P("members"))
        spec = TrainState(learner=P("members"), env=self._env_specs(self.size // per_device))
        by_member = P("members")
        # (the learner is computed alike on every device of the 'envs' axis, from the member's
        # gathered attempts: replicated there, as its spec says, though no type tracks it)
        self._init = jax.jit(jax.shard_map(
            jax.vmap(self.member_init), mesh=self.mesh, in_specs=(by_member,) * 3,
            out_specs=spec, check_vma=False))
        self._iteration = jax.jit(jax.shard_map(
            jax.vmap(self.member_iteration, in_axes=(0, None, 0, None)), mesh=self.mesh,
            in_specs=(spec, P(), by_member, P()),
            out_specs=(spec, by_member, by_member, by_member), check_vma=False))

    def _env_specs(self, local_members: int):
        """How each leaf of the members' environment state lies on the mesh: a member and an
        environment axis first, except where a backend keeps one buffer for a whole call
        (MuJoCo Warp's contacts), which every device holds whole."""
        def reset(key):
            keys = jax.random.split(key, self.local_envs)
            return jax.vmap(lambda k: self.env.reset(k, jnp.float32(0)))(keys)

        keys = jax.random.split(jax.random.PRNGKey(0), local_members)
        shapes = jax.eval_shape(jax.vmap(reset), keys)
        lead = (local_members, self.local_envs)
        self.env_batched = jax.tree.map(lambda s: s.shape[:2] == lead, shapes)
        return jax.tree.map(lambda b: P("members", "envs") if b else P(), self.env_batched)

    # --- one member (traced) ------------------------------------------------------------
    def member_init(self, key: jax.Array, hyper, property_noise) -> TrainState:
        """A member's learner and its environments' first stacks, from the member's key."""
        k_learner, k_env = jax.random.split(key)
        learner = self.sac.init(k_learner, self.cfg.buffer_size, hyper)
        keys = self._local(jax.random.split(k_env, self.cfg.num_envs))
        env = jax.vmap(lambda k: self.env.reset(k, property_noise))(keys)
        return TrainState(learner=learner, env=env)

    def member_iteration(self, state: TrainState, attempts, key: jax.Array, evaluating):
        """One iteration of one member: (state, stats (len(STAT_FIELDS),), metrics, ok). With
        `evaluating` (a traced bool) the member acts with its deterministic policy and learns
        nothing: the evaluation runs this same program."""
        learner = state.learner
        obs = state.env.swipe.obs
        depth, ft = self._gather(obs.depth), self._gather(obs.ft)
        action = jnp.where(evaluating,
                           self.sac.act(learner, depth, ft, None, deterministic=True),
                           self.choose_action(learner, depth, ft, attempts, key))
        env, info = jax.vmap(self.env.step)(state.env, self._local(action))
        info = jax.tree.map(self._gather, info)
        learned, metrics = jax.lax.cond(
            evaluating, lambda: (learner, {k: jnp.float32(0) for k in METRIC_KEYS}),
            lambda: self.learn(learner, depth, ft, action, info.reward, ~info.diverged))
        ok = jnp.stack([jnp.isfinite(x).all() for x in jax.tree.leaves(
            (learned.actor_params, learned.critic_params, learned.log_temperature,
             metrics))]).all()
        # a failed update keeps the old learner; the buffer only gained the iteration's
        # transitions (finite observations, actions of the old parameters), so it is kept
        kept = jax.tree.map(lambda a, b: jnp.where(ok, a, b), learned.replace(buffer=None),
                            learner.replace(buffer=None)).replace(buffer=learned.buffer)
        return TrainState(learner=kept, env=env), _stats(info), metrics, ok

    def choose_action(self, learner, depth, ft, attempts, key):
        """The policy's sampled actions, uniform random ones before `learning_starts`."""
        k_pol, k_rand = jax.random.split(key)
        pol = self.sac.act(learner, depth, ft, k_pol)
        rand = jax.random.uniform(k_rand, pol.shape, minval=-1.0, maxval=1.0)
        return jnp.where(attempts < self.cfg.learning_starts, rand, pol)

    def learn(self, learner, depth, ft, action, reward, valid):
        """Store the attempts, then G gradient steps once the buffer holds a batch."""
        learner = self.sac.observe(learner, depth, ft, action, reward, valid)
        zero = {k: jnp.float32(0) for k in METRIC_KEYS}
        ready = learner.buffer.size >= max(self.cfg.sac.batch_size, 1)
        return jax.lax.cond(ready, lambda s: self.sac.update_many(s, self.cfg.gradient_steps),
                            lambda s: (s, zero), learner)

    def _gather(self, x):
        """A member's environments from every device of the 'envs' axis, in order."""
        if self.mesh.shape["envs"] == 1:
            return x
        return jax.lax.all_gather(x, "envs", axis=0, tiled=True)

    def _local(self, x):
        """This device's slice of a member's environments."""
        if self.mesh.shape["envs"] == 1:
            return x
        start = jax.lax.axis_index("envs") * self.local_envs
        return jax.lax.dynamic_slice_in_dim(x, start, self.local_envs)

    # --- a group (host) -----------------------------------------------------------------
    def init(self, seeds, configs) -> TrainState:
        """The group's state from each member's seed and config (whose traced values, the
        learning rate, target entropy and randomisation width, it takes); the lists are padded
        with copies of their last member."""
        seeds, n = self._padded(seeds), self.size
        hyper = [self.sac.hyper(learning_rate=c.sac.learning_rate,
                                target_entropy=c.sac.target_entropy) for c in configs]
        hyper = jax.tree.map(lambda *v: self._padded(np.asarray(v, np.float32)), *hyper)
        noise = self._padded(np.asarray([c.scenes.property_noise for c in configs], np.float32))
        if any(len(v) != n for v in jax.tree.leaves(hyper) + [noise]):
            raise ValueError("one value per member is needed (or one for all)")
        keys = np.stack([np.asarray(jax.random.PRNGKey(s)) for s in seeds])
        return self._init(self.to_global(keys), jax.tree.map(self.to_global, hyper),
                          self.to_global(noise))

    def iteration(self, state: TrainState, attempts: int, it: int, seeds):
        """One iteration of every member: (state, stats (M, F), metrics {k: (M,)}, ok (M,)),
        the last three on the host. Iteration `it`'s key is fold_in(PRNGKey(seed), it)."""
        seeds = self._padded(seeds)
        keys = np.stack([np.asarray(jax.random.fold_in(jax.random.PRNGKey(s), it))
                         for s in seeds])
        state, stats, metrics, ok = self._iteration(state, attempts, self.to_global(keys),
                                                    False)
        return state, self.to_host(stats), jax.tree.map(self.to_host, metrics), self.to_host(ok)

    def evaluate(self, state: TrainState, seeds, configs, attempts: int) -> np.ndarray:
        """Each member's success rate with its deterministic policy over at least `attempts`
        fresh stacks of the training scenes: rounds of the init program (fresh stacks; its new
        learner is not used) and one iteration each, learning nothing. No program is compiled
        for it."""
        rounds = -(-attempts // self.cfg.num_envs)
        eval_seeds = [10**6 + s for s in self._padded(seeds)]
        successes = np.zeros(self.size)
        for r in range(rounds):
            fresh = self.init([s + 7919 * r for s in eval_seeds], configs)
            probe = state.replace(env=fresh.env)
            _, stats, _, _ = self._iteration(
                probe, self.cfg.learning_starts, self.to_global(np.stack(
                    [np.asarray(jax.random.PRNGKey(s)) for s in eval_seeds])), True)
            successes += self.to_host(stats)[:, 0] * self.cfg.num_envs
        return successes / (rounds * self.cfg.num_envs)

    def _padded(self, values):
        """Per-member values padded to the group's size with copies of the last (one value
        stands for every member)."""
        values = list(values)
        if len(values) == 1:
            values = values * self.size
        return np.asarray(values + values[-1:] * (self.size - len(values)))

    def to_global(self, host: np.ndarray) -> jax.Array:
        """A member-sharded array from the same host values on every process."""
        host = np.asarray(host)
        return jax.make_array_from_callback(host.shape, self.members, lambda idx: host[idx])

    @staticmethod
    def to_host(arr) -> np.ndarray:
        """Every member's values on every process."""
        if jax.process_count() == 1:
            return np.asarray(arr)
        from jax.experimental import multihost_utils

        return np.asarray(multihost_utils.process_allgather(arr, tiled=True))

    def evaluation_program(self, env: PaperStackEnv, batch: int):
        """(learner, key) -> successes of the deterministic policy on `batch` fresh stacks of
        `env`'s scenes, one attempt each; compiled once per env and batch."""
        programs = self.__dict__.setdefault("_evaluation", {})
        if (env.cfg, batch) not in programs:
            def run(learner, key):
                state = env.batch_reset(key, batch)
                obs = state.swipe.obs
                action = self.sac.act(learner, obs.depth, obs.ft, None, deterministic=True)
                return env.batch_step(state, action)[1].reward.sum()

            programs[env.cfg, batch] = jax.jit(run)
        return programs[env.cfg, batch]

    def member(self, state: TrainState, i: int) -> TrainState:
        """Member i's state alone (no member axis; a buffer a backend keeps for a whole call
        stays whole), on every process."""
        def take(state):
            env = jax.tree.map(lambda x, b: x[i] if b else x, state.env, self.env_batched)
            return TrainState(learner=jax.tree.map(lambda x: x[i], state.learner), env=env)

        return jax.jit(take, out_shardings=NamedSharding(self.mesh, P()))(state)


def _stats(info) -> jax.Array:
    """A member's iteration figures in STAT_FIELDS order."""
    cols = [info.reward.mean(), info.duration_s.sum(), info.diverged.astype(jnp.float32).sum()]
    cols += [(info.mode == i).mean() for i in range(len(MODES))]
    return jnp.stack([jnp.asarray(c, jnp.float32) for c in cols])


def tree_is_finite(tree) -> bool:
    leaves = [x for x in jax.tree.leaves(tree) if jnp.issubdtype(jnp.asarray(x).dtype, jnp.floating)]
    return all(bool(jnp.isfinite(x).all()) for x in leaves)


def evaluate(trainer: Trainer, learner, key: jax.Array, attempts: int, scenes) -> float:
    """Success rate of one member's deterministic policy (`learner`, no member axis) over
    `attempts` fresh stacks of `scenes` (a SceneDistribution, its randomisation included),
    scenes other than the training ones (`Trainer.evaluate` runs those): one program compiled
    for them."""
    import dataclasses

    env = trainer.env
    if scenes != env.cfg.scenes:
        env = PaperStackEnv(dataclasses.replace(env.cfg, scenes=scenes))
    batch = min(attempts, trainer.cfg.num_envs * 4)
    run = trainer.evaluation_program(env.sized(batch), batch)
    succ, done = 0.0, 0
    while done < attempts:
        key, k = jax.random.split(key)
        succ += float(run(learner, k))
        done += batch
    return succ / done
