"""MJX: the deepest sheet-on-sheet contact of an attempt, its normal, and what the attempt took.

    python bench/mjx_crossed_contacts.py --actions=0,-14 --actions=0,-5 --json

Each action (x mm, z mm; theta 0, closed) runs from the post-swipe state of the nominal book
(printer, 0 deg unless given) in one scan, and every step's contacts are read. Two link capsules
whose axes have crossed penetrate by both radii; C MuJoCo then gives their contact a normal
along y, across the planar model (`CSimulator.crossed_sheet_contacts`), MJX an in-plane one
(BENCHMARKS.md, "what takes a second sheet"). Prints one JSON row per action: the deepest sheet
contact's depth (m) and normal, the steps in which a sheet contact was deeper than 1.5 radii,
and each sheet's drag.
"""

from __future__ import annotations

import argparse
import json
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def parse_action(text: str) -> tuple[float, float]:
    try:
        x, z = (float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"--actions takes X,Z in mm, got {text!r}")
    return x, z


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--actions", type=parse_action, action="append", required=True,
                    help="X,Z in mm (repeat the flag for more actions)")
    ap.add_argument("--paper", default="printer")
    ap.add_argument("--tilt", type=float, default=0.0)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)

    import jax
    import jax.numpy as jnp
    from mujoco import mjx

    from flipbot_jax import papers, scene, schedule
    from flipbot_jax import swipe as swipe_lib
    from flipbot_jax.sim import SimConfig, Simulator

    sim = Simulator(SimConfig())
    p = jax.tree.map(jnp.asarray, scene.nominal_scene("book", papers.load_paper(args.paper),
                                                      scene.validate_tilt(args.tilt)))
    mm = sim.mj_model
    sheet_geoms = sim.mapper.sheet_contact_geoms
    radius = float(sim.mapper.sheet_radius(jax.device_get(p)))

    @jax.jit
    def run(p, action):
        m = sim.scene_model(p)
        sw = swipe_lib.swipe(sim, m, p, jax.random.PRNGKey(0))
        ctrls = schedule.act_controls(sw.end_pose, action, sim.cfg.motion, jnp)

        def body(d, c):
            d = mjx.step(m, d.replace(ctrl=c))
            return d, (d.contact.frame[:, 0, :], d.contact.dist)

        d, (normals, dists) = jax.lax.scan(body, sw.data, ctrls)
        return normals, dists, d.contact.geom, sim.drag(d.xpos)

    for x_mm, z_mm in args.actions:
        action = jnp.asarray([x_mm * 1e-3, z_mm * 1e-3, 0.0, 1.0])
        normals, dists, geom, drag = jax.device_get(run(p, action))
        sheet = np.array([(int(a), int(b)) in sheet_geoms for a, b in geom])
        depth = np.where(sheet[None, :], -dists, -np.inf)
        t, k = np.unravel_index(np.argmax(depth), depth.shape)
        row = {"paper": args.paper, "tilt": args.tilt, "x_mm": x_mm, "z_mm": z_mm,
               "capsule_radius_m": radius, "deepest_sheet_contact_m": float(depth[t, k]),
               "its_normal": np.round(normals[t, k], 4).tolist(),
               "its_geoms": [mm.geom(int(g)).name for g in geom[k]],
               "steps_deeper_than_1_5_radii": int((depth > 1.5 * radius).any(axis=1).sum()),
               "drag_m": np.round(drag, 5).tolist(),
               "sheets_taken": int((drag > sim.cfg.motion.drag_threshold_m).sum())}
        print(json.dumps(row) if args.json else json.dumps(row, indent=1), flush=True)


if __name__ == "__main__":
    main()
