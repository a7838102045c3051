"""Hyperparameter sweeps: the members of a group train together in one vmapped, jitted program.

A sweep file (TOML) names a preset, fixed overrides, a grid of values and seeds:

    preset = "cpu"
    seeds = [0, 1, 2]
    [set]                               # like train.py --set, for every member
    iterations = 100
    [grid]                              # every combination of these values x seeds is a member
    "sac.learning_rate" = [1e-3, 3e-3]
    "sac.hidden" = [[64, 64], [256, 256]]

Learning rate, target entropy, randomisation width (`scenes.property_noise`) and the seed are
traced (arrays in the learner state): members differing only in those share one compilation.
Every other key changes shapes or the program (batch size, gradient steps per iteration, network
width, encoder) and starts a new group, compiled separately. Members are stacked on a leading
axis that is sharded over all devices (of all processes, after `jax.distributed.initialize`);
a member whose loss or parameters go non-finite is frozen at its last finite state and marked
failed, without stopping the others. Finished groups are recorded as they end, so a crashed
sweep resumes at the first unfinished group.
"""

from __future__ import annotations

import csv
import dataclasses
import itertools
import json
import math
import time
import tomllib
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
from jax.sharding import Mesh, NamedSharding, PartitionSpec as P

from flipbot_jax import replay
from flipbot_jax.outcome import MODES
from flipbot_jax.training import PRESETS, TrainConfig, Trainer, with_overrides, write_json

TRACED = {"sac.learning_rate": "learning_rate", "sac.target_entropy": "target_entropy",
          "scenes.property_noise": "property_noise"}
SWEEP_KEYS = {"preset", "seeds", "set", "grid"}


@dataclasses.dataclass(frozen=True)
class Member:
    index: int
    setting: str          # the grid values, e.g. "sac.learning_rate=0.001"
    seed: int
    cfg: TrainConfig

    @property
    def name(self) -> str:
        return f"{self.setting} seed={self.seed}" if self.setting else f"seed={self.seed}"


@dataclasses.dataclass(frozen=True)
class SweepSpec:
    base: TrainConfig
    grid: tuple[tuple[str, tuple], ...]
    seeds: tuple[int, ...]

    def members(self) -> list[Member]:
        keys = [k for k, _ in self.grid]
        out = []
        for values in itertools.product(*[v for _, v in self.grid]):
            setting = ",".join(f"{k}={_fmt(v)}" for k, v in zip(keys, values))
            for seed in self.seeds:
                over = dict(zip(keys, values), seed=seed)
                try:
                    cfg = with_overrides(self.base, over)
                except ValueError as err:
                    raise ValueError(f"sweep member {setting or 'base'}: {err}") from None
                out.append(Member(len(out), setting, seed, cfg))
        return out

    def groups(self) -> list[list[Member]]:
        """Members sharing one compiled program (all but the traced values equal)."""
        groups: dict[TrainConfig, list[Member]] = {}
        for m in self.members():
            groups.setdefault(static_config(m.cfg, self.base), []).append(m)
        return list(groups.values())


def _fmt(v) -> str:
    return json.dumps(list(v) if isinstance(v, tuple) else v).replace(" ", "")


def static_config(cfg: TrainConfig, base: TrainConfig) -> TrainConfig:
    """The config with the traced values and the seed set to the base's: the group key."""
    over = {k: _get(base, k) for k in TRACED}
    return dataclasses.replace(with_overrides(cfg, over), seed=base.seed)


def load_sweep(path: Path, overrides: dict | None = None) -> SweepSpec:
    """Read and check a sweep file; errors name the field."""
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"sweep file {path} does not exist")
    try:
        raw = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as err:
        raise ValueError(f"sweep file {path} is not valid TOML: {err}") from None
    bad = sorted(set(raw) - SWEEP_KEYS)
    if bad:
        raise ValueError(f"sweep file: unknown field '{bad[0]}' (fields: {sorted(SWEEP_KEYS)})")
    preset = raw.get("preset", "cpu")
    if preset not in PRESETS:
        raise ValueError(f"sweep field 'preset' must be one of {sorted(PRESETS)}, got {preset!r}")
    fixed = dict(raw.get("set", {}))
    fixed.update(overrides or {})
    base = with_overrides(PRESETS[preset], fixed)
    seeds = raw.get("seeds", [base.seed])
    if (not isinstance(seeds, list) or not seeds
            or any(isinstance(s, bool) or not isinstance(s, int) or s < 0 for s in seeds)):
        raise ValueError("sweep field 'seeds' must be a non-empty list of non-negative integers")
    if len(set(seeds)) != len(seeds):
        raise ValueError("sweep field 'seeds' lists a seed twice")
    grid = []
    for key, values in raw.get("grid", {}).items():
        if key == "seed":
            raise ValueError("sweep field 'grid.seed': list seeds in the top-level 'seeds'")
        if not isinstance(values, list) or not values:
            raise ValueError(f"sweep field 'grid.{key}' must be a non-empty list of values")
        values = tuple(tuple(v) if isinstance(v, list) else v for v in values)
        if len(set(values)) != len(values):
            raise ValueError(f"sweep field 'grid.{key}' lists a value twice")
        grid.append((key, values))
    spec = SweepSpec(base, tuple(grid), tuple(seeds))
    spec.members()   # builds every member's config: raises on a bad key or value
    return spec


# --- one group: members stacked, sharded, vmapped ---------------------------------------------

def member_mesh() -> Mesh:
    return Mesh(np.array(jax.devices()), ("members",))


class GroupRunner:
    """Trains the members of one group side by side; members padded to a multiple of devices."""

    def __init__(self, members: list[Member], mesh: Mesh | None = None):
        self.members = members
        self.mesh = mesh or member_mesh()
        n_dev = self.mesh.devices.size
        self.size = -(-len(members) // n_dev) * n_dev        # padded with copies of the last
        self.slots = members + [members[-1]] * (self.size - len(members))
        self.cfg = dataclasses.replace(members[0].cfg, seed=0)
        self.trainer = Trainer(self.cfg)
        res = self.trainer.env.cfg.sim.camera.resolution
        replay.check_fits(self.cfg.buffer_size, self.size // n_dev, (res, res),
                          replay.device_bytes_limit())
        self.sharding = NamedSharding(self.mesh, P("members"))
        self.replicated = NamedSharding(self.mesh, P())
        idx_map = self.sharding.addressable_devices_indices_map((self.size,))
        self.local = sorted({i for idx in idx_map.values() for i in range(self.size)[idx[0]]})
        t = self.trainer
        hyper = [t.sac.hyper(**{name: _get(m.cfg, key) for key, name in TRACED.items()})
                 for m in self.slots]
        self.hyper_host = jax.tree.map(lambda *x: np.stack([np.asarray(v) for v in x]), *hyper)
        self.keys_host = np.stack([np.asarray(jax.random.PRNGKey(m.seed)) for m in self.slots])
        self._keep_finite = jax.jit(_keep_finite)
        self._take = jax.jit(lambda tree, i: jax.tree.map(lambda x: x[i], tree),
                             out_shardings=self.replicated)
        if self.cfg.backend == "mjx":
            self._init = jax.jit(jax.vmap(lambda k, h: t.init(k, h, shard=False)),
                                 out_shardings=self.sharding)
            self._iteration = jax.jit(jax.vmap(t._mjx_iteration, in_axes=(0, 0, None, 0)))
        else:
            self._init = jax.jit(jax.vmap(t.init_learner), out_shardings=self.sharding)
            self._act = jax.jit(jax.vmap(t._choose_action, in_axes=(0, 0, 0, None, 0)))
            self._learn = jax.jit(jax.vmap(t._learn_step))

    # host <-> global arrays over the member axis
    def to_global(self, per_member: dict[int, np.ndarray]):
        """A member-sharded array from this process's members' values."""
        first = np.asarray(per_member[self.local[0]])
        shape = (self.size,) + first.shape
        return jax.make_array_from_callback(
            shape, self.sharding,
            lambda idx: np.stack([np.asarray(per_member[i]) for i in range(self.size)[idx[0]]]))

    def local_values(self, arr) -> dict[int, np.ndarray]:
        out = {}
        for shard in arr.addressable_shards:
            for j, i in enumerate(range(self.size)[shard.index[0]]):
                out[i] = np.asarray(shard.data[j])
        return out

    def gather(self, arr) -> np.ndarray:
        """All members' values on every process."""
        if jax.process_count() == 1:
            return np.asarray(arr)
        from jax.experimental import multihost_utils

        return np.asarray(multihost_utils.process_allgather(arr, tiled=True))

    def init(self):
        keys = self.to_global({i: self.keys_host[i] for i in self.local})
        hyper = jax.tree.map(lambda h: self.to_global({i: h[i] for i in self.local}),
                             self.hyper_host)
        if self.cfg.backend == "mjx":
            return self._init(keys, hyper)
        learners = self._init(keys, hyper)
        envs = {}
        for i in self.local:
            envs[i] = self.trainer.init_env(jnp.asarray(self.keys_host[i]),
                                            float(self.hyper_host.property_noise[i]))
        return learners, envs

    def iteration(self, learners, envs, attempts: int, it: int):
        """One iteration of every member; returns states, per-member stats and metrics."""
        keys = self.to_global({i: np.asarray(jax.random.fold_in(
            jnp.asarray(self.keys_host[i]), it)) for i in self.local})
        if self.cfg.backend == "mjx":
            learners, envs, info, metrics = self._iteration(learners, envs, attempts, keys)
            stats = _stats(info)
        else:
            depth = self.to_global({i: envs[i].obs["depth"] for i in self.local})
            ft = self.to_global({i: envs[i].obs["ft"] for i in self.local})
            action = self._act(learners, depth, ft, attempts, keys)
            local_action = self.local_values(action)
            infos = {}
            for i in self.local:
                envs[i], infos[i] = self.trainer.env.step(
                    envs[i], local_action[i], float(self.hyper_host.property_noise[i]))
            reward = self.to_global({i: infos[i].reward for i in self.local})
            valid = self.to_global({i: ~infos[i].diverged for i in self.local})
            learners, metrics = self._learn(learners, depth, ft, action, reward, valid)
            stats = self.to_global({i: np.asarray(_stats(infos[i]), np.float32)
                                    for i in self.local})
        return learners, envs, stats, metrics

    def keep_finite(self, new, old, metrics):
        """(learners, ok): members whose update went non-finite keep their old state."""
        return self._keep_finite(new, old, metrics)

    def member_state(self, learners, i: int):
        """Member i's learner state, replicated on every process."""
        return jax.tree.map(np.asarray, self._take(learners, i))


STAT_FIELDS = ("success_rate", "robot_s", "diverged") + tuple(f"mode_{m}" for m in MODES)
METRIC_KEYS = ("critic_loss", "actor_loss", "temperature", "q_mean", "entropy")


def _stats(info):
    xp = jnp if isinstance(info.reward, jax.Array) else np
    cols = [info.reward.mean(-1), info.duration_s.sum(-1),
            info.diverged.astype(xp.float32).sum(-1)]
    cols += [(info.mode == i).mean(-1) for i in range(len(MODES))]
    return xp.stack([xp.asarray(c, xp.float32) for c in cols], axis=-1)


def _get(cfg: TrainConfig, dotted: str):
    node = cfg
    for p in dotted.split("."):
        node = getattr(node, p)
    return node


def _member_finite(learner, metrics):
    leaves = [learner.actor_params, learner.critic_params, learner.log_temperature, metrics]
    ok = [jnp.isfinite(x).all() for x in jax.tree.leaves(leaves)]
    return jnp.stack(ok).all()


def _keep_finite(new, old, metrics):
    """Members whose update went non-finite get their old networks, optimiser states and
    normaliser back. The replay buffer is taken from `new` as it is: it only gained the
    iteration's transitions, whose observations are guarded finite and whose actions came from
    the old parameters; selecting it too would copy the largest state (32 members of 100,000
    transitions: 23 GB) for nothing."""
    ok = jax.vmap(_member_finite)(new, metrics)

    def pick(a, b):
        shape = (-1,) + (1,) * (a.ndim - 1)
        return jnp.where(ok.reshape(shape), a, b)

    kept = jax.tree.map(pick, new.replace(buffer=None), old.replace(buffer=None))
    return kept.replace(buffer=new.buffer), ok


# --- the sweep ---------------------------------------------------------------------------------

PROGRESS_FILE = "sweep_progress.json"
METRIC_COLUMNS = ("member", "iteration", "attempts", "robot_hours", "wall_s")


def run_sweep(spec: SweepSpec, out: Path, progress: bool = True, export: bool = True,
              mesh: Mesh | None = None, resume: bool = False) -> list[dict]:
    """Train every member; write the results once (process 0); returns one row per member.

    After each group, its rows and curves go to `out/sweep_progress.json` and a new best
    member's checkpoint to `out/best/`, so `resume=True` after a crash retrains only the
    groups that had not finished (the sweep file must not have changed)."""
    out = Path(out)
    writer = jax.process_index() == 0
    if writer:
        out.mkdir(parents=True, exist_ok=True)
    groups = spec.groups()
    state = dict(members=_fingerprint(spec), groups={}, best=None, best_summary={})
    if resume:
        state = read_progress(out, spec)
    finished = {int(g): v for g, v in state["groups"].items()}
    total = sum(g[0].cfg.iterations for g in groups)
    bar = _progress(total, progress and writer)
    curves: dict[int, list[dict]] = {}
    rows = []
    metrics_path = out / "sweep_metrics.csv"
    if writer:   # on resume, only the finished groups' lines are kept
        with metrics_path.open("w", newline="") as f:
            w = csv.writer(f)
            w.writerow(METRIC_COLUMNS + STAT_FIELDS + METRIC_KEYS + ("failed",))
            for g in sorted(finished):
                for index, curve in finished[g]["curves"].items():
                    w.writerows(_metric_line(int(index), it, r) for it, r in enumerate(curve))
    for g, members in enumerate(groups):
        if g in finished:
            for m in members:
                curves[m.index] = finished[g]["curves"][str(m.index)]
            rows += finished[g]["rows"]
            if bar is not None:
                bar.update(members[0].cfg.iterations)
            continue
        runner = GroupRunner(members, mesh)

        def record(it, attempts, wall, stats, metrics, failed, robot_s):
            lines = []
            for j, m in enumerate(members):
                row = dict(zip(STAT_FIELDS, map(float, stats[j])), attempts=attempts,
                           robot_hours=robot_s[j] / 3600.0, wall_s=wall, failed=bool(failed[j]),
                           **{k: float(metrics[k][j]) for k in METRIC_KEYS})
                curves.setdefault(m.index, []).append(row)
                lines.append(_metric_line(m.index, it, row))
            if writer:
                with metrics_path.open("a", newline="") as f:
                    csv.writer(f).writerows(lines)
            if bar is not None:
                sr = stats[: len(members), 0]
                bar.set_postfix(group=f"{g + 1}/{len(groups)}", best_sr=f"{sr.max():.2f}",
                                failed=int(failed[: len(members)].sum()))
                bar.update(1)

        learners, failed = train_group(runner, record)
        group_rows = [member_row(m, curves[m.index], bool(failed[j]))
                      for j, m in enumerate(members)]
        rows += group_rows
        ok = [j for j, r in enumerate(group_rows) if not r["failed"]]
        if ok:
            j = min(ok, key=lambda j: _rank_key(group_rows[j]))
            if state["best"] is None or _rank_key(group_rows[j]) < _rank_key(state["best"]):
                state["best"] = group_rows[j]
                state["best_summary"] = _replace_best(
                    runner, runner.slots[j], runner.member_state(learners, j), out, export)
        state["groups"][str(g)] = dict(rows=group_rows,
                                       curves={str(m.index): curves[m.index] for m in members})
        if writer:
            write_json(out / PROGRESS_FILE, state)
    if bar is not None:
        bar.close()
    rows.sort(key=_rank_key)
    summary = dict(members=len(rows), groups=len(groups), devices=jax.device_count(),
                   processes=jax.process_count())
    if state["best"] is not None:
        summary["best"] = state["best"]["member"]
        summary.update(state["best_summary"])
    if writer:
        write_results(rows, curves, spec, out)
        write_json(out / "sweep.json", dict(summary, rows=rows))
    return rows


def _metric_line(index: int, it: int, row: dict) -> tuple:
    return ((index, it + 1, row["attempts"], row["robot_hours"], row["wall_s"])
            + tuple(row[k] for k in STAT_FIELDS + METRIC_KEYS) + (int(row["failed"]),))


def _fingerprint(spec: SweepSpec) -> list:
    """What a resumed sweep must share with the one it continues (JSON form)."""
    return json.loads(json.dumps([dict(member=m.index, name=m.name, config=m.cfg.to_dict())
                                  for m in spec.members()]))


def read_progress(out: Path, spec: SweepSpec) -> dict:
    """The progress file of a sweep to resume; errors (missing, malformed, another sweep)
    raise ValueError before anything compiles."""
    path = out / PROGRESS_FILE
    if not path.is_file():
        raise ValueError(f"--resume: {path} does not exist (no group of this sweep finished)")
    try:
        state = json.loads(path.read_text())
    except json.JSONDecodeError as err:
        raise ValueError(f"--resume: {path} is not valid JSON: {err}") from None
    fields = ("members", "groups", "best", "best_summary")
    if not isinstance(state, dict) or any(k not in state for k in fields):
        raise ValueError(f"--resume: {path} is not a sweep progress file (fields: {fields})")
    if state["members"] != _fingerprint(spec):
        raise ValueError(f"--resume: the sweep file differs from the one that {path} was "
                         "written for (members, values or settings changed)")
    if state["best"] is not None and not (out / "best").is_dir():
        if (out / "best.old").is_dir():   # a crash between the two renames of _replace_best
            (out / "best.old").rename(out / "best")
        else:
            raise ValueError(f"--resume: {out / 'best'} (the best member so far) is missing")
    return state


def _sync(name: str) -> None:
    if jax.process_count() > 1:
        from jax.experimental import multihost_utils

        multihost_utils.sync_global_devices(name)


def _replace_best(runner, member, learner, out: Path, export: bool) -> dict:
    """Write a new best member to out/best.staging, then swap it in for out/best."""
    import shutil

    staging, best, old = out / "best.staging", out / "best", out / "best.old"
    if jax.process_index() == 0:
        for folder in (staging, old):
            if folder.exists():
                shutil.rmtree(folder)
    _sync("best: staging cleared")
    summary = _save_best(runner, member, learner, staging, export)
    _sync("best: staged")
    if jax.process_index() == 0:
        if best.exists():
            best.rename(old)
        staging.rename(best)
        if old.exists():
            shutil.rmtree(old)
    _sync("best: in place")
    return summary


def train_group(runner: GroupRunner, on_iteration=None, edit_init=None):
    """All iterations of one group; returns the final (member-stacked) learners and the
    failed flags. `on_iteration(it, attempts, wall_s, stats, metrics, failed, robot_s)` gets
    every member's figures (NumPy, on every process) after each iteration; `edit_init` may
    replace the initial learners (tests use it to break one member)."""
    t0 = time.time()
    learners, envs = runner.init()
    if edit_init is not None:
        learners = edit_init(learners)
    failed = np.zeros(runner.size, bool)
    attempts, robot_s = 0, np.zeros(runner.size)
    for it in range(runner.cfg.iterations):
        new, envs, stats, metrics = runner.iteration(learners, envs, attempts, it)
        learners, ok = runner.keep_finite(new, learners, metrics)
        failed |= ~runner.gather(ok)
        stats, metrics = runner.gather(stats), jax.tree.map(runner.gather, metrics)
        attempts += runner.cfg.num_envs
        robot_s = robot_s + stats[:, 1]
        wall = time.time() - t0
        if on_iteration is not None:
            on_iteration(it, attempts, wall, stats, metrics, failed, robot_s)
        if runner.cfg.max_minutes is not None:
            # the slowest process's clock decides, so that every process stops together
            walls = runner.gather(runner.to_global({i: np.float32(wall) for i in runner.local}))
            if walls.max() > 60 * runner.cfg.max_minutes:
                break
    return learners, failed


def member_row(m: Member, curve: list[dict], failed: bool) -> dict:
    sr = np.array([r["success_rate"] for r in curve])
    smooth = np.convolve(sr, np.ones(3) / 3, mode="valid") if len(sr) >= 3 else sr
    hit = np.nonzero(smooth >= 0.9)[0]
    offset = len(sr) - len(smooth)
    to90 = int(curve[hit[0] + offset]["attempts"]) if len(hit) else None
    return dict(member=m.index, setting=m.setting, seed=m.seed, failed=failed,
                final_success_rate=float(sr[-5:].mean()), attempts_to_90=to90,
                attempts=int(curve[-1]["attempts"]), wall_s=float(curve[-1]["wall_s"]))


def _rank_key(row: dict):
    to90 = row["attempts_to_90"] if row["attempts_to_90"] is not None else math.inf
    return (row["failed"], -row["final_success_rate"], to90, row["member"])


def _save_best(runner: GroupRunner, member: Member, learner, folder: Path, export: bool) -> dict:
    """The best member as an ordinary run: checkpoint (fresh stacks as env state) and export."""
    from flipbot_jax import checkpoint as ckpt_lib
    from flipbot_jax.training import evaluate

    cfg = member.cfg
    env_state = runner.trainer.init_env(jax.random.PRNGKey(cfg.seed),
                                        learner.hyper.property_noise)
    # host arrays: every process holds the same values, so multi-host orbax writes them once
    env_state = jax.tree.map(np.asarray, ckpt_lib._env_tree(env_state))
    mgr = ckpt_lib.manager(folder / "checkpoints", cfg.keep_checkpoints)
    ckpt_lib.save(mgr, cfg.iterations, learner, env_state, cfg,
                  dict(iteration=cfg.iterations, attempts=cfg.iterations * cfg.num_envs,
                       robot_s=0.0, wall_s=0.0))
    out = dict(best_eval_success_rate=evaluate(runner.trainer, learner,
                                               jax.random.PRNGKey(10**6 + cfg.seed)))
    if jax.process_index() == 0:
        write_json(folder / "config.json", cfg.to_dict())
        if export:
            from flipbot_jax.export import export_policy

            export_policy(runner.trainer.sac, learner, cfg, folder / "export")
    return out


# --- results -----------------------------------------------------------------------------------

def aggregate(rows: list[dict]) -> list[dict]:
    """Per setting: mean and spread of the final success rate over seeds, attempts to 90%."""
    by: dict[str, list[dict]] = {}
    for r in rows:
        by.setdefault(r["setting"], []).append(r)
    out = []
    for setting, rs in by.items():
        ok = [r for r in rs if not r["failed"]]
        sr = np.array([r["final_success_rate"] for r in ok]) if ok else np.array([np.nan])
        hits = [r["attempts_to_90"] for r in ok if r["attempts_to_90"] is not None]
        out.append(dict(setting=setting or "base", seeds=len(rs), failed=len(rs) - len(ok),
                        sr_mean=float(sr.mean()), sr_std=float(sr.std()),
                        reached_90=len(hits),
                        attempts_to_90_mean=float(np.mean(hits)) if hits else None))
    out.sort(key=lambda a: (-np.nan_to_num(a["sr_mean"], nan=-1.0),
                            a["attempts_to_90_mean"] or math.inf))
    return out


def write_results(rows: list[dict], curves: dict, spec: SweepSpec, out: Path) -> None:
    fields = ("rank", "member", "setting", "seed", "failed", "final_success_rate",
              "attempts_to_90", "attempts", "wall_s")
    with (out / "sweep_results.csv").open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=fields)
        w.writeheader()
        for k, r in enumerate(rows):
            w.writerow(dict(r, rank=k + 1))
    agg = aggregate(rows)
    lines = ["# Sweep results", "",
             "Settings ranked by final success rate (training batch, mean of the last 5 "
             "iterations), mean and standard deviation over seeds; attempts to 90% = first "
             "point where the 3-iteration mean reaches 0.9.", "",
             "| rank | setting | seeds | failed | success rate | reached 90% | attempts to 90% |",
             "|---|---|---|---|---|---|---|"]
    for k, a in enumerate(agg):
        to90 = f"{a['attempts_to_90_mean']:.0f}" if a["attempts_to_90_mean"] is not None else "-"
        lines.append(f"| {k + 1} | `{a['setting']}` | {a['seeds']} | {a['failed']} | "
                     f"{a['sr_mean']:.3f} ± {a['sr_std']:.3f} | {a['reached_90']}/{a['seeds']} "
                     f"| {to90} |")
    lines += ["", "## Members", "", "| rank | member | setting | seed | failed | success rate "
              "| attempts to 90% |", "|---|---|---|---|---|---|---|"]
    for k, r in enumerate(rows):
        lines.append(f"| {k + 1} | {r['member']} | `{r['setting'] or 'base'}` | {r['seed']} | "
                     f"{'yes' if r['failed'] else 'no'} | {r['final_success_rate']:.3f} | "
                     f"{r['attempts_to_90'] if r['attempts_to_90'] is not None else '-'} |")
    (out / "sweep_results.md").write_text("\n".join(lines) + "\n")
    plot_curves(rows, curves, out / "sweep_curves.png")


def plot_curves(rows: list[dict], curves: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    settings = sorted({r["setting"] for r in rows})
    colors = {s: plt.cm.tab10(i % 10) for i, s in enumerate(settings)}
    fig, ax = plt.subplots(figsize=(8, 4.5))
    seen = set()
    for r in rows:
        c = curves[r["member"]]
        x = [p["attempts"] for p in c]
        y = np.array([p["success_rate"] for p in c])
        k = max(1, len(y) // 20)
        y = np.convolve(y, np.ones(k) / k, mode="same")
        label = (r["setting"] or "base") if r["setting"] not in seen else None
        seen.add(r["setting"])
        ax.plot(x, y, color=colors[r["setting"]], ls="--" if r["failed"] else "-",
                alpha=0.8, label=label)
    ax.set_xlabel("attempts (per member)")
    ax.set_ylabel("success rate (training batch)")
    ax.set_ylim(0, 1)
    ax.grid(alpha=0.3)
    if len(settings) <= 12:
        ax.legend(fontsize=7)
    ax.set_title("Sweep learning curves (dashed: failed)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _progress(total: int, enabled: bool):
    if not enabled:
        return None
    from tqdm import tqdm

    return tqdm(total=total, desc="sweep", unit="it")
