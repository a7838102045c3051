"""train.py / training: config errors, resume equality, the non-finite guard, learning."""

import csv
import json

import jax
import numpy as np
import pytest

from flipbot_jax.training import loop, run
from flipbot_jax.training.config import PRESETS, TrainConfig, with_overrides

TINY = PRESETS["tiny"]

# with the sweep tests, in one worker: they compile the same tiny programs (test_sweep.py)
pytestmark = pytest.mark.xdist_group("tiny_training")


@pytest.mark.parametrize("overrides, field", [
    ({"num_envz": 3}, "num_envz"), ({"sac.lr": 1e-3}, "sac.lr"),
    ({"num_envs": 0}, "num_envs"), ({"sac.learning_rate": -1.0}, "learning_rate"),
    ({"buffer_size": 4}, "buffer_size"), ({"sim.backend": "gpu"}, "backend"),
    ({"scenes.papers": ["cardboard"]}, "cardboard"), ({"scenes.tilts_deg": [90.0]}, "tilt"),
    ({"sim.no_such": 1}, "sim.no_such"), ({"sim.geometry.n_links": 0}, "n_links"),
    ({"sim.geometry.n_links": "seven"}, "sim.geometry.n_links"),
    ({"sim.solver.iterations": 2.5}, "sim.solver.iterations"),
    ({"sim.warp.determinism": "some"}, "determinism"), ({"sim.geometry": 3}, "section"),
    ({"sim.motion.settle_steps": -1}, "settle_steps"), ({"sim.physics.pad_friction": -1.0},
                                                         "pad_friction"),
])
def test_config_errors_name_the_field(overrides, field):
    with pytest.raises(ValueError, match=field):
        with_overrides(TINY, overrides)


def test_sim_overrides_reach_the_config():
    cfg = with_overrides(TINY, {"sim.geometry.n_links": 8, "sim.backend": "jax",
                                "sim.solver.iterations": 20, "scenes.tilts_deg": [0, 30]})
    assert (cfg.sim.geometry.n_links, cfg.sim.backend, cfg.sim.solver.iterations) == (8, "jax", 20)
    assert cfg.scenes.tilts_deg == (0.0, 30.0) and cfg.sim.geometry.n_sheets == 3


def test_config_round_trips_and_format_1_migrates_or_is_refused():
    """config.json as written reads back equal; a format-1 config (no 'format', the backend at
    the top) migrates; a removed physics variant or an unknown format is refused, naming it."""
    cfg = with_overrides(TINY, {"sim.geometry.n_links": 8})
    assert TrainConfig.from_dict(json.loads(json.dumps(cfg.to_dict()))) == cfg
    old = {k: v for k, v in cfg.to_dict().items() if k not in ("format", "sim", "grid")}
    old |= {"backend": "mjx", "solver_iterations": 24, "physics_variant": "default"}
    migrated = TrainConfig.from_dict(old)
    assert (migrated.sim.backend, migrated.sim.solver.iterations) == ("jax", 24)
    with pytest.raises(ValueError, match="physics variant 'coulomb'"):
        TrainConfig.from_dict(old | {"physics_variant": "coulomb"})
    with pytest.raises(ValueError, match="format 'flipbot_jax.train/9'"):
        TrainConfig.from_dict(cfg.to_dict() | {"format": "flipbot_jax.train/9"})


def test_num_envs_must_divide_over_devices():
    cfg = with_overrides(TINY, {"sim.backend": "jax", "num_envs": 5})
    with pytest.raises(ValueError, match="num_envs"):
        cfg.check_devices(2)


def test_train_cli_rejects_unknown_key_and_lists_the_sim_keys(capsys):
    import train

    assert train.main(["--preset", "tiny", "--set", "no_such=1", "--no-progress"]) == 2
    assert "no_such" in capsys.readouterr().err
    assert train.main(["--preset", "tiny", "--set", "sim.no_such=1", "--no-progress"]) == 2
    assert "sim.no_such" in capsys.readouterr().err
    text = train.parser().format_help()
    for key in ("sim.backend", "sim.geometry.n_links", "sim.solver.iterations",
                "sim.warp.determinism", "scenes.papers", "sac.learning_rate"):
        assert key in text, key


def _params(out):
    from flipbot_jax.training import checkpoint as ckpt_lib

    cfg = TrainConfig.from_dict(json.loads((out / "config.json").read_text()))
    mgr = ckpt_lib.manager(out / "checkpoints", cfg.keep_checkpoints)
    template = loop.Trainer.shared(cfg).init([cfg.seed], [cfg])
    state, counters = ckpt_lib.restore_latest(mgr, template, cfg)
    return state.learner, counters


def test_resume_equals_straight_run(tmp_path):
    import train

    straight, split = tmp_path / "straight", tmp_path / "split"
    base = ["--preset", "tiny", "--no-progress", "--set", "checkpoint_every=2"]
    assert train.main(base + ["--out", str(straight), "--set", "iterations=4"]) == 0
    assert train.main(base + ["--out", str(split), "--set", "iterations=2"]) == 0
    assert train.main(["--resume", str(split), "--no-progress", "--set", "iterations=4"]) == 0
    a, ca = _params(straight)
    b, cb = _params(split)
    assert ca["iteration"] == cb["iteration"] == 4 and ca["attempts"] == cb["attempts"]
    for x, y in zip(jax.tree.leaves(a), jax.tree.leaves(b)):
        np.testing.assert_array_equal(np.asarray(x), np.asarray(y))   # bitwise on the CPU
    def rows(run):   # every cell but the wall-clock ones, as written
        return [{k: v for k, v in r.items() if k not in ("wall_s", "attempts_per_s")}
                for r in csv.DictReader((run / "metrics.csv").open())]

    assert rows(straight) == rows(split)
    assert (split / "learning_curve.png").exists() and (split / "export" / "weights.npz").exists()


def test_non_finite_loss_stops_without_checkpoint(tmp_path, monkeypatch):
    cfg = with_overrides(TINY, {"iterations": 3, "checkpoint_every": 1})
    orig = loop.Trainer.learn

    def poisoned(self, learner, depth, ft, action, reward, valid):
        learner, m = orig(self, learner, depth, ft, action, reward, valid)
        bad = learner.buffer.size > 4
        return learner, dict(m, critic_loss=jax.numpy.where(bad, jax.numpy.nan,
                                                            m["critic_loss"]))

    monkeypatch.setattr(loop.Trainer, "learn", poisoned)
    monkeypatch.setattr(loop.Trainer, "_shared", {})   # programs traced with the poison
    with pytest.raises(run.TrainingDiverged, match="non-finite"):
        run.train(cfg, tmp_path, progress=False, export=False)
    steps = sorted(int(p.name) for p in (tmp_path / "checkpoints").iterdir() if p.name.isdigit())
    assert steps == [1]   # the poisoned iteration 2 was never saved


def test_refuses_to_checkpoint_non_finite_state(tmp_path):
    from flipbot_jax.training import checkpoint as ckpt_lib

    state = loop.Trainer.shared(TINY).init([0], [TINY])
    learner = state.learner
    bad = state.replace(learner=learner.replace(log_temperature=learner.log_temperature * np.nan))
    mgr = ckpt_lib.manager(tmp_path / "ck", 2)
    with pytest.raises(ValueError, match="non-finite"):
        ckpt_lib.save(mgr, 1, bad, TINY, {})
    assert mgr.latest_step() is None


def test_a_checkpoint_of_another_format_is_refused_naming_it(tmp_path):
    """A checkpoint written before the backend interface (format flipbot_jax/1) is refused
    with its format named, by resume and by export alike, never a bare KeyError."""
    import orbax.checkpoint as ocp

    from flipbot_jax.export.export import export_checkpoint
    from flipbot_jax.training import checkpoint as ckpt_lib

    mgr = ckpt_lib.manager(tmp_path / "checkpoints", 2)
    mgr.save(1, args=ocp.args.Composite(learner=ocp.args.StandardSave({"w": np.ones(2)}),
                                        meta=ocp.args.JsonSave({"format": "flipbot_jax/1"})))
    mgr.wait_until_finished()
    with pytest.raises(ValueError, match="flipbot_jax/1"):
        export_checkpoint(tmp_path / "checkpoints", tmp_path / "export")
    with pytest.raises(ValueError, match="flipbot_jax/1"):
        ckpt_lib.restore_latest(mgr, loop.Trainer.shared(TINY).init([0], [TINY]), TINY)


def test_short_run_beats_random_actions(tmp_path):
    """~200 simulated attempts on book / printer / 0 deg: far better than random actions."""
    cfg = with_overrides(PRESETS["cpu"], {"iterations": 14, "num_envs": 16, "max_minutes": None,
                                          "eval_attempts": 64})
    summary = run.train(cfg, tmp_path, progress=False, export=False)
    # random actions singulate about 0.2 of the time on this scene (half of them stay open)
    assert summary["eval_success_rate"] >= 0.6, summary
    assert summary["eval_book_printer_0_success_rate"] == summary["eval_success_rate"]


def test_final_evaluation_also_on_book_printer_0(tmp_path, monkeypatch):
    """A run trained on other scenes is evaluated on its own scenes (by the training program,
    learning nothing) and, separately, on the reference scene of the targets (book, printer
    paper of nominal weight, 0 deg)."""
    seen = []
    real = run.evaluate

    def spy(trainer, learner, key, attempts, scenes):
        seen.append(scenes)
        return real(trainer, learner, key, attempts, scenes)

    monkeypatch.setattr(run, "evaluate", spy)
    cfg = with_overrides(TINY, {"iterations": 1, "scenes.tilts_deg": [30.0],
                                "scenes.weight_range": [0.8, 1.2]})
    summary = run.train(cfg, tmp_path, progress=False, export=False)
    assert [(s.tilts_deg, s.weight_range) for s in seen] == [((0.0,), (1.0, 1.0))]
    assert seen[0].property_noise == cfg.scenes.property_noise
    assert 0.0 <= summary["eval_success_rate"] <= 1.0
    assert 0.0 <= summary["eval_book_printer_0_success_rate"] <= 1.0


def test_evaluation_runs_the_training_program():
    """Trainer.evaluate: the deterministic policy on fresh stacks through the compiled
    training iteration (no new program), the same rate twice."""
    trainer = loop.Trainer.shared(TINY)
    state = trainer.init([0], [TINY])
    trainer.iteration(state, 0, 0, [0])
    compiled = trainer._iteration._cache_size()
    a = trainer.evaluate(state, [0], [TINY], 8)
    b = trainer.evaluate(state, [0], [TINY], 8)
    assert a.shape == (1,) and 0.0 <= a[0] <= 1.0 and a[0] == b[0]
    # the shared trainer may hold programs of other tests in this worker: count new ones
    assert trainer._iteration._cache_size() == compiled
