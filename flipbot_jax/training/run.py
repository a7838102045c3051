"""A training run: the one training function (`loop.Trainer`) for a single member, with what a
run writes: metrics.csv, TensorBoard scalars, orbax checkpoints, the learning curve, the final
evaluation in summary.json and the exported policy. A crash loses at most the iterations since
the last checkpoint; `resume=True` continues from it.
"""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path

import jax
import numpy as np

from flipbot_jax.training import checkpoint as ckpt_lib
from flipbot_jax.training import outputs
from flipbot_jax.training.config import TrainConfig
from flipbot_jax.training.loop import METRIC_KEYS, STAT_FIELDS, Trainer, evaluate

METRIC_FIELDS = ("iteration", "attempts", "success_rate", "robot_hours", "wall_s",
                 "attempts_per_s") + METRIC_KEYS + ("diverged",) + tuple(
    f for f in STAT_FIELDS if f.startswith("mode_"))


class TrainingDiverged(RuntimeError):
    """A loss or a parameter became non-finite; no checkpoint was written for it."""


def train(cfg: TrainConfig, out: Path, resume: bool = False, progress: bool = True,
          export: bool = True, final_eval: bool = True) -> dict:
    """Run (or resume) training into `out`; returns a summary dict."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    t_init = time.time()
    trainer = Trainer.shared(cfg)
    seeds = [cfg.seed]
    manager = ckpt_lib.manager(out / "checkpoints", cfg.keep_checkpoints)
    state = trainer.init(seeds, [cfg])
    start_it, attempts, robot_s, wall_offset = 0, 0, 0.0, 0.0
    if resume:
        restored = ckpt_lib.restore_latest(manager, state, cfg)
        if restored is None:
            raise ValueError(f"--resume: no finished checkpoint under {out / 'checkpoints'}")
        state, counters = restored
        start_it, attempts = counters["iteration"], counters["attempts"]
        robot_s, wall_offset = counters["robot_s"], counters["wall_s"]
    init_s = time.time() - t_init
    metrics_path = out / "metrics.csv"
    rows = [r for r in outputs.read_rows(metrics_path) if r["iteration"] <= start_it] \
        if resume else []
    writer = outputs.tensorboard(out)
    bar = outputs.Progress(cfg.iterations, start_it, bar=progress)
    t0 = time.time() - wall_offset
    for it in range(start_it, cfg.iterations):
        t_it = time.time()
        state, stats, metrics, ok = trainer.iteration(state, attempts, it, seeds)
        m = {k: float(v[0]) for k, v in metrics.items()}
        if not ok[0]:
            raise TrainingDiverged(
                f"non-finite loss or parameters at iteration {it}: {m}; the last good "
                f"checkpoint is kept under {out / 'checkpoints'}")
        s = dict(zip(STAT_FIELDS, map(float, stats[0])))
        attempts += cfg.num_envs
        robot_s += s["robot_s"]
        row = dict(iteration=it + 1, attempts=attempts, success_rate=s["success_rate"],
                   robot_hours=robot_s / 3600.0, wall_s=time.time() - t0,
                   attempts_per_s=cfg.num_envs / max(time.time() - t_it, 1e-9),
                   diverged=int(s["diverged"]), **m,
                   **{k: v for k, v in s.items() if k.startswith("mode_")})
        rows.append(row)
        outputs.write_rows(metrics_path, rows, METRIC_FIELDS)
        if writer is not None:
            for k, v in row.items():
                writer.add_scalar(k, v, attempts)
        bar.update(success=f"{row['success_rate']:.2f}", q_loss=f"{m['critic_loss']:.3f}",
                   att_s=f"{row['attempts_per_s']:.0f}")
        last = it + 1 == cfg.iterations
        out_of_time = cfg.max_minutes is not None and row["wall_s"] > 60 * cfg.max_minutes
        if (it + 1) % cfg.checkpoint_every == 0 or last or out_of_time:
            ckpt_lib.save(manager, it + 1, state, cfg,
                          dict(iteration=it + 1, attempts=attempts, robot_s=robot_s,
                               wall_s=row["wall_s"]))
        if out_of_time:
            break
    bar.close()
    if writer is not None:
        writer.close()
    outputs.plot_learning_curve(rows, out / "learning_curve.png")
    summary = dict(iterations=len(rows), attempts=attempts, robot_hours=robot_s / 3600.0,
                   init_s=init_s, wall_s=rows[-1]["wall_s"] if rows else 0.0,
                   final_success_rate=float(np.mean([r["success_rate"] for r in rows[-5:]]))
                   if rows else 0.0, backend=cfg.sim.backend)
    outputs.write_json(out / "summary.json", summary)   # kept if an evaluation dies
    learner = trainer.member(state, 0).learner
    if final_eval:
        summary["eval_success_rate"] = float(trainer.evaluate(state, seeds, [cfg],
                                                              cfg.eval_attempts)[0])
        outputs.write_json(out / "summary.json", summary)
        reference = book_printer_0(cfg.scenes)
        k_eval = jax.random.fold_in(jax.random.PRNGKey(cfg.seed), 10**6)
        summary["eval_book_printer_0_success_rate"] = (
            summary["eval_success_rate"] if reference == cfg.scenes
            else evaluate(trainer, learner, k_eval, cfg.eval_attempts, scenes=reference))
        outputs.write_json(out / "summary.json", summary)
    if export:
        from flipbot_jax.export.export import export_policy

        export_policy(trainer.sac, learner, cfg, out / "export")
    return summary


def book_printer_0(scenes):
    """The reference scene of the training targets (book, printer paper of nominal weight,
    0 deg), with the distribution's own noise and page count."""
    return dataclasses.replace(scenes, scenarios=("book",), papers=("printer",),
                               tilts_deg=(0.0,), weight_range=(1.0, 1.0))

