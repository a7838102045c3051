"""train.py / training: config errors, resume equality, the non-finite guard, learning."""

import csv
import json

import jax
import numpy as np
import pytest

from flipbot_jax import training
from flipbot_jax.training import PRESETS, TrainConfig, with_overrides

TINY = PRESETS["tiny"]

# with the sweep tests, in one worker: they compile the same tiny programs (test_sweep.py)
pytestmark = pytest.mark.xdist_group("tiny_training")


@pytest.mark.parametrize("overrides, field", [
    ({"num_envz": 3}, "num_envz"), ({"sac.lr": 1e-3}, "sac.lr"),
    ({"num_envs": 0}, "num_envs"), ({"sac.learning_rate": -1.0}, "learning_rate"),
    ({"buffer_size": 4}, "buffer_size"), ({"backend": "gpu"}, "backend"),
    ({"scenes.papers": ["cardboard"]}, "cardboard"), ({"scenes.tilts_deg": [90.0]}, "tilt"),
])
def test_config_errors_name_the_field(overrides, field):
    with pytest.raises(ValueError, match=field):
        with_overrides(TINY, overrides)


def test_num_envs_must_divide_over_devices():
    cfg = with_overrides(TINY, {"backend": "mjx", "num_envs": 5})
    with pytest.raises(ValueError, match="num_envs"):
        cfg.check_devices(2)


def test_train_cli_rejects_unknown_key(capsys):
    import train

    assert train.main(["--preset", "tiny", "--set", "no_such=1", "--no-progress"]) == 2
    assert "no_such" in capsys.readouterr().err


def _params(out):
    from flipbot_jax import checkpoint as ckpt_lib

    cfg = TrainConfig.from_dict(json.loads((out / "config.json").read_text()))
    trainer = training.Trainer(cfg)
    template, env_template = trainer.init(jax.random.PRNGKey(cfg.seed))
    mgr = ckpt_lib.manager(out / "checkpoints", cfg.keep_checkpoints)
    learner, _, counters = ckpt_lib.restore_latest(mgr, template, env_template, cfg)
    return learner, counters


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
    orig = training.Trainer.iteration

    def poisoned(self, learner, env_state, attempts, key):
        learner, env_state, info, m = orig(self, learner, env_state, attempts, key)
        if attempts >= 4:
            m["critic_loss"] = float("nan")
        return learner, env_state, info, m

    monkeypatch.setattr(training.Trainer, "iteration", poisoned)
    with pytest.raises(training.TrainingDiverged, match="non-finite"):
        training.train(cfg, tmp_path, progress=False, export=False)
    steps = sorted(int(p.name) for p in (tmp_path / "checkpoints").iterdir() if p.name.isdigit())
    assert steps == [1]   # the poisoned iteration 2 was never saved


def test_refuses_to_checkpoint_non_finite_state(tmp_path):
    from flipbot_jax import checkpoint as ckpt_lib

    trainer = training.Trainer(TINY)
    learner, env_state = trainer.init(jax.random.PRNGKey(0))
    bad = learner.replace(log_temperature=learner.log_temperature * np.nan)
    mgr = ckpt_lib.manager(tmp_path / "ck", 2)
    with pytest.raises(ValueError, match="non-finite"):
        ckpt_lib.save(mgr, 1, bad, env_state, TINY, {})
    assert mgr.latest_step() is None


def test_short_run_beats_random_actions(tmp_path):
    """~200 simulated attempts on book / printer / 0 deg: far better than random actions."""
    cfg = with_overrides(PRESETS["cpu"], {"iterations": 14, "num_envs": 16, "max_minutes": None,
                                          "eval_attempts": 64})
    summary = training.train(cfg, tmp_path, progress=False, export=False)
    # random actions singulate about 0.2 of the time on this scene (half of them stay open)
    assert summary["eval_success_rate"] >= 0.6, summary
    assert summary["eval_book_printer_0_success_rate"] == summary["eval_success_rate"]


def test_final_evaluation_also_on_book_printer_0(tmp_path, monkeypatch):
    """A run trained on other scenes is evaluated on its own scenes and, separately, on the
    reference scene of the targets (book, printer paper of nominal weight, 0 deg)."""
    seen = []
    real = training.evaluate

    def spy(trainer, learner, key, attempts=None):
        seen.append(trainer.cfg.scenes)
        return real(trainer, learner, key, attempts)

    monkeypatch.setattr(training, "evaluate", spy)
    cfg = with_overrides(TINY, {"iterations": 1, "scenes.tilts_deg": [30.0],
                                "scenes.weight_range": [0.8, 1.2]})
    summary = training.train(cfg, tmp_path, progress=False, export=False)
    assert [s.tilts_deg for s in seen] == [(30.0,), (0.0,)]
    assert [s.weight_range for s in seen] == [(0.8, 1.2), (1.0, 1.0)]
    assert seen[1].property_noise == cfg.scenes.property_noise
    assert 0.0 <= summary["eval_book_printer_0_success_rate"] <= 1.0
