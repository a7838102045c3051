"""Simulated swipe logs of any paper, in the robot's log format.

`simulate` swipes a stack of PAPER (a Table II name or a paper JSON) on C MuJoCo with the real
set-up's nuisance (`env/nuisance.py`: each sheet's variation, the camera's noise and bias, the
arm's repeatability, the F/T sensor's noise on every reading) at random pages, and writes
LOGS/swipes.jsonl in the format of `flipbot_jax/export/swipe_log.py`: the simulator's own
timeline (1 kHz, the touch's 280 readings), the commanded wrist trajectory of the touch, the
surface the depth crop gave. With `probe_press_m`, each swipe is followed by the second press
at its spot that deep below it (`motion.deeper_touch`, planned from the swipe's own look), both
records sharing the swipe's `spot`. The robot's log holds its own timeline (the authors' code: 2 s at
100 Hz); a fit compares the phases' means of the two.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np


def simulate(paper_name: str, scenario: str, tilt_deg: float, swipes: int, seed: int,
             out: Path, sim_cfg=None, nuisance=None, probe_press_m: float | None = None) -> Path:
    """Write `swipes` simulated swipes of the paper to out/swipes.jsonl (and after each, with
    `probe_press_m`, its second press); returns its path."""
    import jax

    from flipbot_jax.env.nuisance import Nuisance
    from flipbot_jax.env.swipe import press_again, swipe
    from flipbot_jax.evaluation.protocols import attempt_scene
    from flipbot_jax.export.swipe_log import SwipeLog
    from flipbot_jax.papers import load_paper
    from flipbot_jax.physics import camera, motion
    from flipbot_jax.physics.backend import make_physics
    from flipbot_jax.physics.config import SimConfig
    from flipbot_jax.physics.scene import (DEFAULT_PAGES, scenario_index, stack_scenes,
                                           validate_tilt)

    paper = load_paper(paper_name)
    scenario_index(scenario)
    validate_tilt(tilt_deg)
    if isinstance(swipes, bool) or not isinstance(swipes, int) or swipes < 1:
        raise ValueError(f"--swipes must be an integer >= 1, got {swipes!r}")
    sim_cfg = sim_cfg or SimConfig(backend="c")
    if probe_press_m is not None:
        motion.check_extra_press(probe_press_m)
    nuisance = Nuisance() if nuisance is None else nuisance
    out = Path(out)
    path = out / "swipes.jsonl"
    if path.exists():
        raise ValueError(f"{path} exists: a log is never overwritten")
    physics = make_physics(sim_cfg)
    rng = np.random.default_rng(seed)
    last_page = max(DEFAULT_PAGES[scenario] - sim_cfg.geometry.n_sheets, 1)
    pages = rng.integers(0, last_page, swipes) if scenario != "single" else np.zeros(swipes, int)
    stack_rng = np.random.default_rng([seed, 1])   # one stack, one robot set-up
    scenes = [attempt_scene(scenario, paper, tilt_deg, int(page), stack_rng, rng, nuisance)
              for page in pages]
    batch = stack_scenes(scenes)

    def one(p, key):
        return swipe(physics, physics.scene_model(p), p, key, ft_series=True)

    results = jax.device_get(jax.jit(jax.vmap(one))(batch, jax.random.split(
        jax.random.PRNGKey(seed), swipes)))
    touches = np.asarray(results.touch, np.float64)
    probes = None
    if probe_press_m is not None:   # each swipe's touch pressing deeper, from the same look
        deeper = motion.deeper_touch(touches, probe_press_m, sim_cfg.motion)

        def again(p, touch, key):
            return press_again(physics, physics.scene_model(p), p, touch, key)

        probe_keys = jax.random.split(jax.random.fold_in(jax.random.PRNGKey(seed), 2), swipes)
        probes = jax.device_get(jax.jit(jax.vmap(again))(batch, deeper, probe_keys))
    cam = sim_cfg.camera
    dt = sim_cfg.solver.timestep_s
    out.mkdir(parents=True, exist_ok=True)
    with SwipeLog(path, ft_rate_hz=1.0 / dt, paper=paper.name,
                  note=f"simulated: C MuJoCo, seed {seed}, the default nuisance") as log:
        for i in range(swipes):
            if results.diverged[i]:
                continue   # a diverged simulation is no measurement
            depth = np.asarray(results.obs.depth[i], np.float64)
            surface = float(camera.surface_estimate(depth, cam))
            touch = touches[i]
            t = (np.arange(len(touch)) + 1) * dt
            if probes is None:
                log.record(scenario, tilt_deg, int(pages[i]), surface,
                           dict(t_s=t, x_m=touch[:, 0], z_m=touch[:, 1]),
                           t, np.asarray(results.ft_series[i], np.float64))
                continue
            if probes[1][i]:
                continue
            for z, series in ((touch, results.ft_series[i]), (deeper[i], probes[0][i])):
                log.record(scenario, tilt_deg, int(pages[i]), surface,
                           dict(t_s=t, x_m=z[:, 0], z_m=z[:, 1]), t,
                           np.asarray(series, np.float64), spot=i)
    return path
