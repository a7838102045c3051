"""An example controller loop for the real robot, runnable against the simulated scene.

Where the robot plugs in: `Robot.depth_crop()` (the wrist camera's 60x60 crop, metres),
`Robot.swipe()` (zero the F/T sensor while hovering with open fingers, then descend,
pressurise, rub and return the F/T reading: N and N*m, sensor frame; see the manifest),
`Robot.execute(action)` (move, flip and report how many sheets moved: the robot's own check,
page numbers by OCR in the paper). `SimulatedRobot` implements them with the simulator (C
MuJoCo); only NumPy and the exported module are needed by the loop itself. With `--log
PATH` every swipe is appended to a swipe log (the export's `swipe_log.py`: the F/T it read,
the swipe's parameters, the surface the depth gave), the robot's data for calibration.
With `--probe-press MM` as well, each swipe is followed by `Robot.press_again(MM / 1000)`: a
second press at the swipe's spot, MM deeper, planned from the same look (the depth camera is
not read again), logged beside the swipe with one `spot`. The step in fz between the two
presses does not depend on the camera's depth error; `calibrate fit` gives the pair one press
offset. The policy does not read the second press.

    python examples/robot_loop.py EXPORT_DIR [--attempts 20] [--paper printer] [--tilt 0]
                                             [--log swipes.jsonl [--probe-press 1.0]]
"""

from __future__ import annotations

import argparse
import importlib.util
import sys
from pathlib import Path

import numpy as np


def load_swipe_log(folder: Path):
    """The export folder's swipe log module (NumPy and the standard library only)."""
    spec = importlib.util.spec_from_file_location("swipe_log", folder / "swipe_log.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def load_policy(folder: Path):
    spec = importlib.util.spec_from_file_location("flipbot_policy", folder / "flipbot_policy.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules["flipbot_policy"] = mod
    spec.loader.exec_module(mod)
    return mod.Policy.load(folder)


class SimulatedRobot:
    """Stand-in robot: a book in the simulator. Replace these three methods on the real robot."""

    def __init__(self, paper: str, tilt: float, seed: int = 0):
        sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
        import jax

        from flipbot_jax.env.env import EnvConfig, PaperStackEnv, jitted_reset_and_step
        from flipbot_jax.env.scenes import SceneDistribution
        from flipbot_jax.papers import load_paper

        self.jax = jax
        noise = SceneDistribution(tilt_jitter_deg=0.0, property_noise=0.0)
        env = PaperStackEnv(EnvConfig(scenes=noise))
        self.physics, self._again = env.physics, {}
        self.reset_to, self.step, _ = jitted_reset_and_step(env)
        self.grid, self.noise = env.cfg.grid, noise
        self.motion, self.camera = env.cfg.sim.motion, env.cfg.sim.camera
        self.paper, self.tilt, self.page = load_paper(paper), tilt, 0
        self.key = jax.random.PRNGKey(seed)
        self._state = None

    def depth_crop(self) -> np.ndarray:
        from flipbot_jax.physics.scene import nominal_scene, stack_scenes

        scene = nominal_scene("book", self.paper, self.tilt, page=self.page,
                              ft_noise_std=self.noise.nuisance.ft_noise_std,
                              depth_noise_std_m=self.noise.nuisance.depth_precision_m)
        self.key, key = self.jax.random.split(self.key)
        self._scene = scene
        self._state = self.reset_to(stack_scenes([scene]), key)
        return np.asarray(self._state.swipe.obs.depth[0])

    def swipe(self) -> np.ndarray:
        return np.asarray(self._state.swipe.obs.ft[0])

    def _surface(self) -> float:
        from flipbot_jax.physics import camera

        return float(camera.surface_estimate(np.asarray(self._state.swipe.obs.depth[0]),
                                             self.camera))

    def press_again(self, extra_press_m: float) -> np.ndarray:
        """The F/T reading of a second press at the last swipe's spot, `extra_press_m` deeper,
        planned from the swipe's look (its surface), from the stack as the swipe found it."""
        jax, mo = self.jax, self.motion
        if extra_press_m not in self._again:
            import jax.numpy as jnp

            from flipbot_jax.env.scenes import canonical
            from flipbot_jax.env.swipe import press_again
            from flipbot_jax.physics import motion

            physics = self.physics

            def again(scene, surface, key):
                scene = canonical(scene)
                touch, _ = motion.swipe_controls(jnp.asarray(surface, physics.float_dtype),
                                                 physics.cfg.geometry.pad_radius_m,
                                                 jnp.zeros(2), mo, jnp)
                series, _ = press_again(physics, physics.scene_model(scene), scene,
                                        motion.deeper_touch(touch, extra_press_m, mo, jnp), key)
                start, stop = mo.ft_window()
                return series[start:stop].mean(axis=0)

            self._again[extra_press_m] = jax.jit(again)
        self.key, key = jax.random.split(self.key)
        self._pressed = (extra_press_m, np.asarray(self._again[extra_press_m](
            self._scene, self._surface(), key)))
        return self._pressed[1]

    def swipe_record(self, second_press: bool = False) -> dict:
        """What the last swipe (or its second press) logs: its parameters, the surface its
        depth gave, the F/T (the simulator reports one reading, the mean of the hold's last
        30 ms)."""
        mo = self.motion
        extra, ft = self._pressed if second_press else (0.0, self.swipe())
        return dict(scenario="book", tilt_deg=self.tilt, page=self.page,
                    surface_m=self._surface(),
                    commanded=dict(tolerance_m=mo.tolerance_m, press_m=mo.swipe_press_m + extra,
                                   rub_m=mo.rub_m),
                    ft_t_s=[mo.swipe_steps * 1e-3], ft_values=[np.asarray(ft).tolist()])

    def execute(self, action) -> int:
        values = np.array([[action.x_mm, action.z_mm, action.theta_deg, float(action.close)]])
        _, info = self.step(self._state, self.grid.to_unit(values).astype(np.float32))
        moved = int(info.sheets_moved[0])
        self.page += moved
        return moved


def main(argv=None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("export_dir")
    ap.add_argument("--attempts", type=int, default=20)
    ap.add_argument("--paper", default="printer")
    ap.add_argument("--tilt", type=float, default=0.0)
    ap.add_argument("--log", default=None, help="append every swipe to this new swipe log")
    ap.add_argument("--probe-press", type=float, default=None, metavar="MM",
                    help="with --log: after each swipe, a second press at its spot this many "
                    "mm deeper, logged beside it")
    args = ap.parse_args(argv)
    if args.probe_press is not None and not args.log:
        ap.error("--probe-press records into the swipe log: give --log too")
    if args.probe_press is not None and not 0 < args.probe_press <= 3.0:
        ap.error(f"--probe-press must be in (0, 3] mm, got {args.probe_press}")
    policy = load_policy(Path(args.export_dir))
    robot = SimulatedRobot(args.paper, args.tilt)
    log = None
    if args.log:
        log = load_swipe_log(Path(args.export_dir)).SwipeLog(
            args.log, ft_rate_hz=1000.0, paper=args.paper, note="examples/robot_loop.py")
    successes = 0
    for i in range(args.attempts):
        depth = robot.depth_crop()          # 1. look
        ft = robot.swipe()                  # 2. swipe and sense
        if log is not None and args.probe_press is None:
            log.record(**robot.swipe_record())
        elif log is not None:             # 2b. press again, deeper, at the same spot
            robot.press_again(args.probe_press * 1e-3)
            log.record(**robot.swipe_record(), spot=i)
            log.record(**robot.swipe_record(second_press=True), spot=i)
        action = policy.act(depth, ft)      # 3. decide (raises on bad readings)
        moved = robot.execute(action)       # 4. act, flip, check
        successes += moved == 1
        print(f"attempt {i + 1:3d}: x {action.x_mm:+.0f} mm z {action.z_mm:+.0f} mm "
              f"theta {action.theta_deg:.0f} deg close {action.close} -> {moved} sheet(s)")
    print(f"success rate {successes / args.attempts:.2f}")
    if log is not None:
        log.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
