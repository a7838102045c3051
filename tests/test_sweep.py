"""Sweeps: file checks, grouping, member == single run, failure isolation, devices, processes."""

import csv
import json
import os
import socket
import subprocess
import sys
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from flipbot_jax.training import checkpoint as ckpt_lib
from flipbot_jax.training import loop, run, sweep

ROOT = Path(__file__).resolve().parents[1]

# the sweep and training tests build the same tiny programs: one worker compiles them once
# (pytest-xdist --dist loadgroup; the suite's compilation cache is one per worker)
pytestmark = pytest.mark.xdist_group("tiny_training")
SWEEP_TOML = """
preset = "tiny"
seeds = [0, 1]
[set]
iterations = 3
[grid]
"sac.learning_rate" = [1e-3, 3e-3]
"""


def write(tmp_path, text, name="s.toml"):
    p = tmp_path / name
    p.write_text(text)
    return p


@pytest.mark.parametrize("text, field", [
    ('presett = "tiny"', "presett"),
    ('preset = "huge"', "preset"),
    ('seeds = []', "seeds"),
    ('seeds = [1, 1]', "seeds"),
    ('[grid]\n"sac.learning_rate" = []', "grid.sac.learning_rate"),
    ('[grid]\n"sac.learning_rat" = [0.1]', "sac.learning_rat"),
    ('[grid]\n"sac.learning_rate" = [2.0]', "learning_rate"),
    ('[grid]\nseed = [1, 2]', "grid.seed"),
    ('[set]\nnum_envs = 0', "num_envs"),
    ('preset = [', "TOML"),
])
def test_bad_sweep_file_names_the_field(tmp_path, text, field):
    with pytest.raises(ValueError, match=field.replace(".", r"\.")):
        sweep.load_sweep(write(tmp_path, text))


def test_traced_values_share_a_group_and_shapes_split(tmp_path):
    spec = sweep.load_sweep(write(tmp_path, """
preset = "tiny"
seeds = [0, 1, 2]
[grid]
"sac.learning_rate" = [1e-3, 3e-3]
"sac.target_entropy" = [-3.0, -1.0]
"scenes.property_noise" = [0.5, 1.0]
"sac.batch_size" = [8, 16]
"""))
    groups = spec.groups()
    assert len(spec.members()) == 2 * 2 * 2 * 2 * 3
    assert sorted(len(g) for g in groups) == [24, 24]
    assert {g[0].cfg.sac.batch_size for g in groups} == {8, 16}


def leaves_close(a, b, atol):
    for x, y in zip(jax.tree.leaves(a), jax.tree.leaves(b)):
        np.testing.assert_allclose(np.asarray(x, np.float64), np.asarray(y, np.float64),
                                   atol=atol, rtol=0)


def test_member_equals_training_it_alone(tmp_path):
    # four members like SWEEP_TOML's (the same compiled programs), one seed, two traced grids
    text = (SWEEP_TOML.replace("seeds = [0, 1]", "seeds = [1]")
            + '"scenes.property_noise" = [0.5, 1.0]\n')
    spec = sweep.load_sweep(write(tmp_path, text))
    (group,) = spec.groups()
    assert len(group) == 4
    trainer = sweep.group_trainer(group)
    state, failed = sweep.train_group(trainer, group)
    assert not failed.any()
    member = next(m for m in group if m.seed == 1 and m.cfg.sac.learning_rate == 3e-3
                  and m.cfg.scenes.property_noise == 0.5)
    run.train(member.cfg, tmp_path / "alone", progress=False, export=False)
    template = loop.Trainer.shared(member.cfg).init([member.cfg.seed], [member.cfg])
    alone, _ = ckpt_lib.restore_latest(
        ckpt_lib.manager(tmp_path / "alone" / "checkpoints", 3), template, member.cfg)
    alone = jax.tree.map(lambda x: x[0], alone.learner)
    mine = trainer.member(state, member.index).learner
    assert int(mine.gradient_steps) == int(alone.gradient_steps) > 0
    # matrix products of four members and of one round differently in the last bit: 1e-5
    leaves_close(mine, alone, atol=1e-5)
    other = trainer.member(state, 0).learner
    assert not np.allclose(np.asarray(jax.tree.leaves(other.actor_params)[0]),
                           np.asarray(jax.tree.leaves(mine.actor_params)[0]))


def test_failed_member_is_isolated(tmp_path):
    (group,) = sweep.load_sweep(write(tmp_path, SWEEP_TOML)).groups()
    trainer = sweep.group_trainer(group)
    clean, failed = sweep.train_group(trainer, group)
    assert not failed.any()

    def poison(state):
        bad = jax.tree.map(lambda x: x.at[0].set(jnp.nan), state.learner.critic_params)
        return state.replace(learner=state.learner.replace(critic_params=bad))

    broken, failed = sweep.train_group(trainer, group, edit_init=poison)
    assert failed.tolist() == [True, False, False, False]
    # the failed member keeps its old networks; its buffer still took the (finite) transitions
    assert np.isnan(np.asarray(jax.tree.leaves(broken.learner.critic_params)[0][0])).all()
    np.testing.assert_array_equal(np.asarray(broken.learner.buffer.size),
                                  np.asarray(clean.learner.buffer.size))
    for i in (1, 2, 3):
        leaves_close(trainer.member(broken, i).learner, trainer.member(clean, i).learner, atol=0)


def run_train(args, timeout=600):
    return subprocess.run([sys.executable, str(ROOT / "train.py"), *args, "--no-progress"],
                          cwd=ROOT, capture_output=True, text=True, timeout=timeout)


def metrics_table(path):
    with open(path) as f:
        rows = list(csv.DictReader(f))
    return np.array([[float(v) for k, v in r.items() if k != "wall_s"] for r in rows])


@pytest.fixture(scope="module")
def one_device_sweep(tmp_path_factory):
    """SWEEP_TOML run once on this process's one device: (sweep file, output folder)."""
    tmp = tmp_path_factory.mktemp("one_device")
    spec_path = write(tmp, SWEEP_TOML)
    rows = sweep.run_sweep(sweep.load_sweep(spec_path), tmp / "one", progress=False)
    assert len(rows) == 4
    return spec_path, tmp / "one"


def test_sweep_writes_its_outputs(one_device_sweep):
    _, one = one_device_sweep
    for name in ("sweep_results.csv", "sweep_results.md", "sweep_curves.png", "sweep_metrics.csv",
                 "best/export/weights.npz", "best/config.json"):
        assert (one / name).exists(), name
    ckpt_lib.read_meta(one / "best" / "checkpoints")
    md = (one / "sweep_results.md").read_text()
    assert "sac.learning_rate=0.001" in md and "±" in md
    assert json.loads((one / "sweep.json").read_text())["devices"] == 1


TWO_GROUPS_TOML = """
preset = "tiny"
seeds = [0]
[set]
iterations = 2
eval_attempts = 4
[grid]
"sac.hidden" = [[16, 16], [32, 32]]
"""


def test_resume_after_a_crash_retrains_only_unfinished_groups(tmp_path, monkeypatch):
    spec_path = write(tmp_path, TWO_GROUPS_TOML)
    spec = sweep.load_sweep(spec_path)
    straight, crashed = tmp_path / "straight", tmp_path / "crashed"
    want = sweep.run_sweep(spec, straight, progress=False, export=False)
    with pytest.raises(ValueError, match="does not exist"):
        sweep.read_progress(crashed, spec)

    real, calls = sweep.train_group, []

    def crash_in_second_group(trainer, *args, **kw):
        calls.append(len(calls))
        if len(calls) == 2:
            raise RuntimeError("killed")
        return real(trainer, *args, **kw)

    monkeypatch.setattr(sweep, "train_group", crash_in_second_group)
    with pytest.raises(RuntimeError, match="killed"):
        sweep.run_sweep(spec, crashed, progress=False, export=False)
    assert len(json.loads((crashed / "sweep_progress.json").read_text())["groups"]) == 1
    assert (crashed / "best" / "checkpoints").is_dir()

    calls.clear()
    got = sweep.run_sweep(spec, crashed, progress=False, export=False, resume=True)
    assert len(calls) == 1                                    # only the unfinished group
    drop = lambda rows: [{k: v for k, v in r.items() if k != "wall_s"} for r in rows]
    assert drop(got) == drop(want)
    np.testing.assert_array_equal(metrics_table(crashed / "sweep_metrics.csv"),
                                  metrics_table(straight / "sweep_metrics.csv"))
    assert json.loads((crashed / "sweep.json").read_text())["best"] == want[0]["member"]

    other = write(tmp_path, TWO_GROUPS_TOML.replace("iterations = 2", "iterations = 3"), "o.toml")
    with pytest.raises(ValueError, match="differs"):
        sweep.read_progress(crashed, sweep.load_sweep(other))
    res = run_train(["--sweep", str(other), "--resume", str(crashed)])
    assert res.returncode == 2 and "differs" in res.stderr


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("localhost", 0))
        return s.getsockname()[1]


def test_two_processes_of_two_devices_match_one_device(one_device_sweep, tmp_path):
    """jax.distributed: two processes with two devices each train the four members one per
    device, and every member's metrics equal those of the one-device run."""
    spec_path, one = one_device_sweep
    out = tmp_path / "dist"
    addr = f"localhost:{free_port()}"
    flags = os.environ.get("XLA_FLAGS", "") + " --xla_force_host_platform_device_count=2"
    procs = [subprocess.Popen(
        [sys.executable, str(ROOT / "train.py"), "--sweep", str(spec_path), "--out", str(out),
         "--no-progress", "--coordinator", addr, "--num-processes", "2", "--process-id", str(i)],
        cwd=ROOT, env=dict(os.environ, XLA_FLAGS=flags.strip()),
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) for i in range(2)]
    outs = [p.communicate(timeout=600) for p in procs]
    for p, (_, err) in zip(procs, outs):
        assert p.returncode == 0, err[-3000:]
    summary = json.loads((out / "sweep.json").read_text())
    assert (summary["processes"], summary["devices"], summary["members"]) == (2, 4, 4)
    assert len(metrics_table(out / "sweep_metrics.csv")) == 4 * 3   # written once
    reports = ['"members": 4' in o for o, _ in outs]
    assert reports == [True, False]                                 # only process 0 reports
    np.testing.assert_allclose(metrics_table(out / "sweep_metrics.csv"),
                               metrics_table(one / "sweep_metrics.csv"), atol=1e-5, rtol=0)
