"""The NumPy-only export: parity with the JAX policy, safety of loading and acting."""

import hashlib
import io
import json
import os
import shutil
import subprocess
import sys
import venv

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from flipbot_jax.agents.sac.learner import SAC, SACConfig
from flipbot_jax.env.actions import ActionGrid
from flipbot_jax.export import export as export_lib
from flipbot_jax.training.config import PRESETS, with_overrides


# the exported policy is built once, in one worker (pytest-xdist --dist loadgroup)
pytestmark = pytest.mark.xdist_group("export")


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    cfg = PRESETS["tiny"]
    sac = SAC(SACConfig(hidden=(32, 32), latent=16), (60, 60))
    state = sac.init(jax.random.PRNGKey(3), 16)
    # a normaliser that is not the identity
    feats = jax.random.normal(jax.random.PRNGKey(4), (50, 60, 60)) * 0.002 + 0.24
    ft = jax.random.normal(jax.random.PRNGKey(5), (50, 6)) * 0.2
    state = sac.observe(state, feats, ft, jnp.zeros((50, 4)), jnp.zeros(50), jnp.ones(50, bool))
    out = tmp_path_factory.mktemp("export") / "policy"
    export_lib.export_policy(sac, state, cfg, out)
    sys.path.insert(0, str(out))
    import flipbot_policy  # noqa: E402

    sys.path.remove(str(out))
    return sac, state, out, flipbot_policy


def random_obs(key, n):
    k1, k2, k3 = jax.random.split(key, 3)
    depth = 0.24 + 0.004 * jax.random.normal(k1, (n, 60, 60)) + 0.01 * jax.random.uniform(k2, (n, 1, 1))
    ft = jax.random.normal(k3, (n, 6)) * jnp.array([0.3, 0.05, 0.3, 0.01, 0.02, 0.01])
    return np.asarray(depth), np.asarray(ft)


def test_parity_on_random_and_simulated_observations(exported):
    sac, state, out, mod = exported
    policy = mod.Policy.load(out)
    grid = ActionGrid()
    depth, ft = random_obs(jax.random.PRNGKey(7), 1000)
    # simulated observations: swipes on C MuJoCo scenes of every scenario and paper
    from flipbot_jax.env.landscape import swipe_scenes
    from flipbot_jax.papers import BUILTIN_PAPERS
    from flipbot_jax.physics.backend import make_physics
    from flipbot_jax.physics.config import SimConfig
    from flipbot_jax.physics.scene import nominal_scene

    scenes = [nominal_scene(s, BUILTIN_PAPERS[p], t, ft_noise_std=0.002, depth_noise_std_m=3e-4)
              for s in ("book", "box", "single") for p in BUILTIN_PAPERS for t in (0.0, 30.0, 60.0)]
    obs = swipe_scenes(make_physics(SimConfig()), (scenes * 4)[:100]).obs
    depth = np.concatenate([depth, np.asarray(obs.depth)])
    ft = np.concatenate([ft, np.asarray(obs.ft)])
    jax_pre = np.asarray(sac.act(state, jnp.asarray(depth, jnp.float32), jnp.asarray(ft, jnp.float32),
                                 None, deterministic=True))
    jax_grid = grid.snap(jax_pre)
    np_pre = np.stack([policy.pre_grid(d, f) for d, f in zip(depth, ft)])
    assert np.abs(np_pre - jax_pre).max() < 1e-5
    np_grid = np.array([[a.x_mm, a.z_mm, a.theta_deg, float(a.close)]
                        for a in (policy.act(d, f) for d, f in zip(depth, ft))])
    np.testing.assert_array_equal(np_grid, jax_grid)
    lo = np.array([-6, -6, 0, 0]); hi = np.array([6, 6, 3, 1])
    assert (np_grid >= lo).all() and (np_grid <= hi).all()


def _rewrite(out, tmp_path, arrays, pickle=False):
    dst = tmp_path / "tampered"
    shutil.copytree(out, dst)
    buf = io.BytesIO()
    np.savez(buf, **arrays, allow_pickle=pickle) if pickle else np.savez(buf, **arrays)
    blob = buf.getvalue()
    (dst / "weights.npz").write_bytes(blob)
    m = json.loads((dst / "manifest.json").read_text())
    m["weights_sha256"] = hashlib.sha256(blob).hexdigest()
    (dst / "manifest.json").write_text(json.dumps(m))
    return dst


def test_tampered_weights_refused(exported, tmp_path):
    _, _, out, mod = exported
    dst = tmp_path / "t"
    shutil.copytree(out, dst)
    blob = bytearray((dst / "weights.npz").read_bytes())
    blob[-40] ^= 0xFF
    (dst / "weights.npz").write_bytes(bytes(blob))
    with pytest.raises(mod.PolicyError, match="SHA-256"):
        mod.Policy.load(dst)


def test_pickled_missing_nonfinite_and_wrong_shape_arrays_refused(exported, tmp_path):
    _, _, out, mod = exported
    with np.load(out / "weights.npz") as npz:
        arrays = {k: npz[k] for k in npz.files}
    bad = dict(arrays)
    bad["normalizer/mean"] = np.array([{"evil": 1}], dtype=object)
    with pytest.raises(mod.PolicyError, match="pickled"):
        mod.Policy.load(_rewrite(out, tmp_path / "a", bad))
    bad = dict(arrays)
    del bad["normalizer/std"]
    with pytest.raises(mod.PolicyError, match="missing"):
        mod.Policy.load(_rewrite(out, tmp_path / "b", bad))
    bad = dict(arrays)
    bad["normalizer/std"] = bad["normalizer/std"].copy()
    bad["normalizer/std"][0] = np.nan
    with pytest.raises(mod.PolicyError, match="non-finite"):
        mod.Policy.load(_rewrite(out, tmp_path / "c", bad))
    bad = dict(arrays)
    bad["normalizer/std"] = np.ones(8)
    with pytest.raises(mod.PolicyError, match="shape"):
        mod.Policy.load(_rewrite(out, tmp_path / "d", bad))


def test_bad_inputs_refused(exported):
    _, _, out, mod = exported
    policy = mod.Policy.load(out)
    depth, ft = np.full((60, 60), 0.24), np.zeros(6)
    policy.act(depth, ft)
    with pytest.raises(mod.PolicyError, match="shape"):
        policy.act(np.zeros((59, 60)), ft)
    with pytest.raises(mod.PolicyError, match="shape"):
        policy.act(depth, np.zeros(5))
    d = depth.copy(); d[3, 3] = np.nan
    with pytest.raises(mod.PolicyError, match="non-finite"):
        policy.act(d, ft)
    with pytest.raises(mod.PolicyError, match="non-finite"):
        policy.act(depth, np.array([0, 0, np.inf, 0, 0, 0]))
    with pytest.raises(mod.PolicyError, match="fz"):
        policy.act(depth, np.array([0, 0, 150.0, 0, 0, 0]))
    with pytest.raises(mod.PolicyError, match="range"):
        policy.act(np.full((60, 60), -0.1), ft)


def test_module_runs_with_numpy_only(exported, tmp_path):
    _, _, out, _ = exported
    env_dir = tmp_path / "venv"
    venv.create(env_dir, with_pip=True, system_site_packages=False)
    py = env_dir / "bin" / "python"
    subprocess.run([str(py), "-m", "pip", "install", "-q", "numpy"], check=True, timeout=300)
    code = ("import sys, numpy as np; sys.path.insert(0, sys.argv[1]); import flipbot_policy as fp;"
            "p = fp.Policy.load(sys.argv[1]); a = p.act(np.full((60, 60), 0.24), np.zeros(6));"
            "import swipe_log; assert swipe_log.FORMAT;"
            "import importlib.util as u; assert u.find_spec('jax') is None; print(a)")
    r = subprocess.run([str(py), "-c", code, str(out)], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert "Action(" in r.stdout


def test_eval_and_robot_loop_run_the_exported_module(exported, capsys, tmp_path):
    """eval.py --policy ... --backend c and the example controller loop, on C MuJoCo."""
    import eval as eval_cli
    from examples import robot_loop

    _, _, out, _ = exported
    assert eval_cli.main(["--policy", str(out), "--backend", "c", "--scenario", "single",
                          "--paper", "coated", "--tilt", "30", "--single-attempts", "3",
                          "--batch", "1", "--no-flexflip", "--out", str(tmp_path), "--json"]) == 0
    rows = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert rows[0]["attempts"] == 3 and rows[0]["method"] == "exported"
    assert 0.0 <= rows[0]["sr_low"] <= rows[0]["sr"] <= rows[0]["sr_high"] <= 1.0
    log = tmp_path / "swipes.jsonl"
    assert robot_loop.main([str(out), "--attempts", "2", "--log", str(log)]) == 0
    assert "success rate" in capsys.readouterr().out
    header, swipes = robot_loop.load_swipe_log(out).read_log(log, min_swipes=2)
    assert header["paper"] == "printer" and [s["page"] for s in swipes][0] == 0
    assert swipes[0]["ft"]["values"].shape == (1, 6) and swipes[0]["surface_m"] > 0
    # the second press: logged beside its swipe, one spot, one surface, 1 mm deeper, harder
    probed = tmp_path / "probed.jsonl"
    assert robot_loop.main([str(out), "--attempts", "1", "--log", str(probed),
                            "--probe-press", "1.0"]) == 0
    capsys.readouterr()
    _, (first, second) = robot_loop.load_swipe_log(out).read_log(probed, min_swipes=2)
    assert first["spot"] == second["spot"] == 0 and first["surface_m"] == second["surface_m"]
    assert second["commanded"]["press_m"] == pytest.approx(first["commanded"]["press_m"] + 1e-3)
    assert second["ft"]["values"][0, 2] < first["ft"]["values"][0, 2] < 0
    assert eval_cli.main(["--policy", str(out), "--tilt", "80"]) == 2


def test_eval_takes_several_runs_in_one_batch(exported, capsys, tmp_path):
    """Several policies of one method (one per training seed) in one eval.py call: a table per
    run, their mean with the lowest and highest run as its interval, Flex&Flip's rows shared."""
    import csv

    import eval as eval_cli

    _, _, out, _ = exported
    assert eval_cli.main(["--policy", str(out), "--policy", str(out), "--backend", "c",
                          "--scenario", "single", "--paper", "coated", "--tilt", "0",
                          "--single-attempts", "2", "--batch", "1", "--out", str(tmp_path),
                          "--json"]) == 0
    rows = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert sorted((r["method"], r["run"]) for r in rows) == [("exported", 0), ("exported", 1),
                                                             ("flexflip", "")]
    for k in (0, 1):
        with (tmp_path / f"run_{k}" / "table.csv").open() as f:
            assert {r["method"] for r in csv.DictReader(f)} == {"flexflip", "exported"}
    with (tmp_path / "table.csv").open() as f:
        mean = {r["method"]: r for r in csv.DictReader(f)}
    runs = [r["sr"] for r in rows if r["method"] == "exported"]
    assert float(mean["exported"]["sr"]) == pytest.approx(sum(runs) / 2)
    assert float(mean["exported"]["sr_low"]) == min(runs) and mean["exported"]["run"] == "mean"
    assert "lowest, highest run" in (tmp_path / "table.md").read_text()
    assert "error" in json.loads((tmp_path / "summary.json").read_text())   # no Flipbot here


def test_manifest_says_how_the_ft_was_read(exported, tmp_path):
    """The robot must read F/T the way training did: the manifest follows the simulator's
    motion config, and records the whole training config."""
    sac, state, out, _ = exported
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["observation"]["ft"]["reading"].startswith("mean of the last 30 readings")
    cfg = with_overrides(PRESETS["tiny"], {"sim.motion.ft_average_steps": 20})
    export_lib.export_policy(sac, state, cfg, tmp_path / "other")
    manifest = json.loads((tmp_path / "other" / "manifest.json").read_text())
    assert manifest["observation"]["ft"]["reading"].startswith("mean of the last 20 readings "
                                                               "(20 ms)")
    assert manifest["trained_with"]["config"]["sim"]["motion"]["ft_average_steps"] == 20


SAVE_ON_SECOND_DEVICE = """
import sys
from pathlib import Path
import jax
from flipbot_jax.export import export as export_lib
from flipbot_jax.training import checkpoint as ckpt_lib
from flipbot_jax.training.config import PRESETS
from flipbot_jax.training.loop import Trainer

cfg = PRESETS["tiny"]
trainer = Trainer(cfg, devices=jax.devices()[1:])
state = trainer.init([0], [cfg])   # as a run on another machine's device
ckpt_lib.save(ckpt_lib.manager(Path(sys.argv[1]), 2), 1, state, cfg, {})
learner = jax.tree.map(lambda x: x[0], state.learner)
export_lib.export_policy(trainer.sac, learner, cfg, Path(sys.argv[2]))   # from memory
"""


def test_checkpoint_from_other_devices_exports_here(tmp_path):
    # A checkpoint names the devices its arrays were saved from; restoring without naming this
    # process's device fails where those do not exist (a GPU run's checkpoint on a CPU).
    flags = os.environ.get("XLA_FLAGS", "") + " --xla_force_host_platform_device_count=2"
    env = dict(os.environ, XLA_FLAGS=flags.strip(), JAX_PLATFORMS="cpu")   # the suite's flags kept
    subprocess.run([sys.executable, "-c", SAVE_ON_SECOND_DEVICE, str(tmp_path / "checkpoints"),
                    str(tmp_path / "from_memory")], env=env, check=True, capture_output=True)
    assert len(jax.devices()) == 1
    out = export_lib.export_checkpoint(tmp_path / "checkpoints", tmp_path / "policy")
    restored, direct = np.load(out / "weights.npz"), np.load(tmp_path / "from_memory" / "weights.npz")
    assert sorted(restored.files) == sorted(direct.files)
    for name in direct.files:
        np.testing.assert_array_equal(restored[name], direct[name], err_msg=name)
