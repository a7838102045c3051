"""Soft Actor-Critic for one-attempt episodes (a contextual bandit), in pure JAX.

Every attempt is one step and done, so the critic's target is the reward itself: there is no
bootstrapping past the attempt. Target critics are kept (Polyak-averaged) for the general
discounted case (`gamma > 0`), where they form the bootstrap; with `gamma = 0` they do not
enter the loss. The learner state is one pytree (`LearnerState`); `update` is pure.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import jax
import jax.numpy as jnp
import optax
from flax import struct

from flipbot_jax.agents.sac import networks
from flipbot_jax.agents.sac.replay import ReplayBuffer


@dataclasses.dataclass(frozen=True)
class SACConfig:
    learning_rate: float = 3e-3          # the paper's Adam learning rate
    batch_size: int = 64
    hidden: tuple[int, ...] = (256, 256)
    latent: int = 64
    encoder: str = "pooled"
    target_entropy: float = -3.0
    init_temperature: float = 0.1
    tau: float = 0.005
    gamma: float = 0.0
    no_prop: bool = False                 # Flipbot-w/o prop: zeros in place of F/T
    ft_dropout: float = 0.0               # share of each gradient batch trained without F/T

    def __post_init__(self):
        if not (self.learning_rate > 0 and self.learning_rate < 1):
            raise ValueError(f"sac field 'learning_rate' must be in (0, 1), got {self.learning_rate}")
        if not isinstance(self.batch_size, int) or self.batch_size < 1:
            raise ValueError("sac field 'batch_size' must be a positive integer")
        if self.encoder not in networks.ENCODERS:
            raise ValueError(f"sac field 'encoder' must be one of {networks.ENCODERS}")
        if not self.hidden or any((not isinstance(h, int)) or h < 1 for h in self.hidden):
            raise ValueError("sac field 'hidden' must be a non-empty list of positive integers")
        if not 0 < self.tau <= 1:
            raise ValueError("sac field 'tau' must be in (0, 1]")
        if not 0 <= self.gamma < 1:
            raise ValueError("sac field 'gamma' must be in [0, 1)")
        if not self.init_temperature > 0:
            raise ValueError("sac field 'init_temperature' must be positive")
        if not 0 <= self.ft_dropout < 1:
            raise ValueError(f"sac field 'ft_dropout' must be in [0, 1), got {self.ft_dropout}")
        if self.no_prop and self.ft_dropout:
            raise ValueError("sac field 'ft_dropout' has no F/T to drop with no_prop set")


@struct.dataclass
class Normalizer:
    """Running mean / variance of the 7 pooled features (exported with the policy)."""

    count: Any
    mean: Any
    m2: Any

    @classmethod
    def create(cls, dim: int = 7):
        return cls(count=jnp.float32(1e-4), mean=jnp.zeros(dim), m2=jnp.ones(dim) * 1e-4)

    def update(self, x, weight=None):
        """Chan's parallel update with a batch (n, dim); weight (n,) masks rows out."""
        w = jnp.ones(x.shape[0]) if weight is None else weight.astype(jnp.float32)
        n = w.sum()
        bmean = (w[:, None] * x).sum(0) / jnp.maximum(n, 1.0)
        bm2 = (w[:, None] * (x - bmean) ** 2).sum(0)
        tot = self.count + n
        delta = bmean - self.mean
        mean = self.mean + delta * n / tot
        m2 = self.m2 + bm2 + delta**2 * self.count * n / tot
        return Normalizer(count=tot, mean=mean, m2=m2)

    @property
    def std(self):
        return jnp.sqrt(self.m2 / self.count + 1e-8)

    def __call__(self, x):
        return jnp.clip((x - self.mean) / self.std, -10.0, 10.0)


def drop_ft(features, key, rate: float):
    """Normalised features (n, 7) with the six F/T columns set to 0, the normaliser's mean, in
    a random share `rate` of the rows (modality dropout). The mean depth is kept: a critic and
    actor trained on such batches also learn the press from the depth alone, and lean on the
    F/T only as far as it adds to it."""
    dropped = jax.random.bernoulli(key, rate, features.shape[:-1])[..., None]
    keep = jnp.arange(features.shape[-1]) == 0
    return jnp.where(dropped & ~keep, 0.0, features)


@struct.dataclass
class Hyper:
    """Hyperparameters held as arrays in the learner state, so that a sweep traces them."""

    learning_rate: Any
    target_entropy: Any


@struct.dataclass
class LearnerState:
    actor_params: Any
    critic_params: Any
    target_critic_params: Any
    log_temperature: Any
    actor_opt: Any
    critic_opt: Any
    temperature_opt: Any
    normalizer: Normalizer
    buffer: ReplayBuffer
    key: Any
    gradient_steps: Any
    hyper: Hyper


class SAC:
    """Networks, optimisers and the pure update of the learner."""

    def __init__(self, cfg: SACConfig, depth_shape: tuple[int, int]):
        self.cfg = cfg
        self.depth_shape = depth_shape
        # what the replay buffer keeps of the crop: all of it for the conv encoder, nothing
        # (a 1x1 placeholder) where the encoder reads the pooled features alone
        self.stored_depth_shape = tuple(depth_shape) if cfg.encoder == "conv" else (1, 1)
        self.actor = networks.Actor(cfg.hidden, cfg.latent, cfg.encoder)
        self.critic = networks.TwinCritic(cfg.hidden, cfg.latent, cfg.encoder)
        # Adam's moment scaling; the step size is applied from `LearnerState.hyper`
        self.opt = optax.scale_by_adam()
        # one compiled program builds the whole state (eager flax init compiles every
        # initialiser on its own: about 80 small programs)
        self._initial_state = jax.jit(self._build_state, static_argnums=1)

    def features(self, depth, ft):
        if self.cfg.no_prop:
            ft = jnp.zeros_like(ft)
        return networks.pooled_features(depth, ft)

    def hyper(self, **overrides) -> Hyper:
        """The config's hyperparameters as arrays; keyword overrides for sweep members."""
        v = dict(learning_rate=self.cfg.learning_rate, target_entropy=self.cfg.target_entropy)
        v.update(overrides)
        return Hyper(**{k: jnp.float32(x) for k, x in v.items()})

    def init(self, key: jax.Array, buffer_size: int, hyper: Hyper | None = None) -> LearnerState:
        """Fresh networks, optimisers, normaliser and an empty buffer of `buffer_size` rows."""
        return self._initial_state(key, buffer_size, self.hyper() if hyper is None else hyper)

    def _build_state(self, key: jax.Array, buffer_size: int, hyper: Hyper) -> LearnerState:
        k_a, k_c, k_s = jax.random.split(key, 3)
        f = jnp.zeros((1, 7))
        dep = jnp.zeros((1,) + self.depth_shape)
        actor_params = self.actor.init(k_a, f, dep)
        critic_params = self.critic.init(k_c, f, dep, jnp.zeros((1, 4)))
        log_t = jnp.log(jnp.float32(self.cfg.init_temperature))
        return LearnerState(
            actor_params=actor_params, critic_params=critic_params,
            target_critic_params=critic_params, log_temperature=log_t,
            actor_opt=self.opt.init(actor_params), critic_opt=self.opt.init(critic_params),
            temperature_opt=self.opt.init(log_t), normalizer=Normalizer.create(),
            buffer=ReplayBuffer.create(buffer_size, self.stored_depth_shape), key=k_s,
            gradient_steps=jnp.int32(0), hyper=hyper)

    # --- acting -------------------------------------------------------------------------
    def policy_output(self, actor_params, normalizer, depth, ft):
        """Pre-tanh mean and log-std for raw observations (depth m, F/T N and N*m)."""
        f = normalizer(self.features(depth, ft))
        return self.actor.apply(actor_params, f, depth)

    def act(self, state: LearnerState, depth, ft, key, deterministic: bool = False):
        mean, log_std = self.policy_output(state.actor_params, state.normalizer, depth, ft)
        if deterministic:
            return jnp.tanh(mean)
        return networks.sample_action(mean, log_std, key)[0]

    # --- learning -----------------------------------------------------------------------
    def update(self, state: LearnerState) -> tuple[LearnerState, dict]:
        """One gradient step on critics, actor and temperature from a replay sample."""
        cfg = self.cfg
        key, k_batch, k_pi = jax.random.split(state.key, 3)
        batch = state.buffer.sample(k_batch, cfg.batch_size)
        f = state.normalizer(batch.features)
        if cfg.ft_dropout:   # a key of its own only then: runs without it keep their streams
            k_pi, k_drop = jax.random.split(k_pi)
            f = drop_ft(f, k_drop, cfg.ft_dropout)
        depth = batch.depth.astype(jnp.float32)
        alpha = jnp.exp(state.log_temperature)
        lr = state.hyper.learning_rate

        def step(opt_state, grads, params):
            upd, opt_state = self.opt.update(grads, opt_state, params)
            return optax.apply_updates(params, jax.tree.map(lambda u: -lr * u, upd)), opt_state

        def critic_loss(cp):
            q = self.critic.apply(cp, f, depth, batch.action)
            target = batch.reward  # one attempt, done: no bootstrap (gamma = 0)
            return ((q - target[None]) ** 2).mean(), q.mean()

        (lc, q_mean), gc = jax.value_and_grad(critic_loss, has_aux=True)(state.critic_params)
        critic_params, critic_opt = step(state.critic_opt, gc, state.critic_params)

        def actor_loss(ap):
            mean, log_std = self.actor.apply(ap, f, depth)
            a, logp = networks.sample_action(mean, log_std, k_pi)
            q = self.critic.apply(critic_params, f, depth, a).min(axis=0)
            return (alpha * logp - q).mean(), logp.mean()

        (la, logp), ga = jax.value_and_grad(actor_loss, has_aux=True)(state.actor_params)
        actor_params, actor_opt = step(state.actor_opt, ga, state.actor_params)

        def temp_loss(lt):
            return -(lt * jax.lax.stop_gradient(logp + state.hyper.target_entropy))

        lt_loss, gt = jax.value_and_grad(temp_loss)(state.log_temperature)
        log_t, temperature_opt = step(state.temperature_opt, gt, state.log_temperature)

        target = jax.tree.map(lambda t, p: (1 - cfg.tau) * t + cfg.tau * p,
                              state.target_critic_params, critic_params)
        new = state.replace(actor_params=actor_params, critic_params=critic_params,
                            target_critic_params=target, log_temperature=log_t,
                            actor_opt=actor_opt, critic_opt=critic_opt,
                            temperature_opt=temperature_opt, key=key,
                            gradient_steps=state.gradient_steps + 1)
        metrics = dict(critic_loss=lc, actor_loss=la, temperature=alpha, q_mean=q_mean,
                       entropy=-logp)
        return new, metrics

    def update_many(self, state: LearnerState, n: int) -> tuple[LearnerState, dict]:
        """n gradient steps in a lax.scan; metrics averaged."""
        state, metrics = jax.lax.scan(lambda s, _: self.update(s), state, None, length=n)
        return state, jax.tree.map(jnp.mean, metrics)

    def observe(self, state: LearnerState, depth, ft, action, reward, valid) -> LearnerState:
        """Insert a batch of attempts (invalid = diverged are kept out) and update the normaliser."""
        feats = self.features(depth, ft)
        kept = depth if self.cfg.encoder == "conv" else jnp.zeros(
            depth.shape[:-2] + self.stored_depth_shape, depth.dtype)
        return state.replace(
            buffer=state.buffer.insert(feats, kept, action, reward, valid),
            normalizer=state.normalizer.update(feats, valid))
