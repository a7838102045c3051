"""Pictures of a simulated swipe and attempt: a GIF of the whole motion and a PNG of its moments,
drawn by `mujoco.Renderer` from the states C MuJoCo stepped through in the environment's own
swipe and attempt (`CPhysics(record=True)`).

    python -m flipbot_jax.render --scenario book --paper printer --tilt 0 --action 0,-2,0,1 \\
        --gif docs/attempt.gif --png docs/attempt.png

On a machine without a display MuJoCo draws through EGL (or OSMesa: MUJOCO_GL=osmesa).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from pathlib import Path

import numpy as np

PHASES = ("settle", "swipe", "attempt")
SHEET_RGBA = ((0.98, 0.97, 0.92, 1.0), (0.86, 0.88, 0.95, 1.0), (0.82, 0.92, 0.84, 1.0))


def record_attempt(sim_cfg, scene, action_values, key=None):
    """(physics, [(phase, C model, (T, nstate) states)], swipe result, outcome) of one swipe
    and one attempt with grid values `action_values` (mm, mm, deg, close) in `scene`."""
    from flipbot_jax.env.actions import ActionGrid
    from flipbot_jax.env.landscape import every_action
    from flipbot_jax.physics.c_backend import CPhysics

    physics = CPhysics(dataclasses.replace(sim_cfg, backend="c"), record=True)
    action_si = ActionGrid().physical(np.asarray(action_values, np.float64))[None]
    sw, out = every_action(physics, scene, action_si, key)
    if len(physics.recorded) != len(PHASES):
        raise RuntimeError(f"expected {len(PHASES)} rollouts, recorded {len(physics.recorded)}")
    phases = [(name, physics.models(scenes)[0], traj[0])
              for name, (scenes, traj) in zip(PHASES, physics.recorded)]
    return physics, phases, sw, out


def _look(m):
    """The scene's colours for the picture: each sheet its own tint, the finger shown."""
    import mujoco

    for k, rgba in enumerate(SHEET_RGBA):
        for g in range(m.ngeom):
            name = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, g) or ""
            if name.startswith(f"sheet{k}_") and name.endswith("_surface"):
                m.geom_rgba[g] = rgba
    m.geom_rgba[m.geom("table").id] = (0.35, 0.33, 0.3, 1.0)
    m.vis.headlight.ambient[:] = 0.45
    m.vis.headlight.diffuse[:] = 0.55
    return m


def frames(phases, every: int = 6, size=(360, 240), camera=None):
    """[(phase, step, RGB image)] every `every` steps of each phase, and the last step."""
    import mujoco

    from flipbot_jax.physics.c_backend import STATE_SPEC

    width, height = size
    cam = mujoco.MjvCamera()
    cam.lookat[:] = (0.12, 0.0, 0.01)
    cam.distance, cam.azimuth, cam.elevation = 0.26, 215.0, -28.0
    for k, v in (camera or {}).items():   # lookat (3,), distance, azimuth, elevation
        if k == "lookat":
            cam.lookat[:] = v
        else:
            setattr(cam, k, v)
    option = mujoco.MjvOption()
    option.geomgroup[:] = 0
    for group in (1, 2, 3):   # sheets as the camera sees them, the supports, the gripper
        option.geomgroup[group] = 1
    option.sitegroup[:] = 0
    out = []
    for phase, m, traj in phases:
        m = _look(m)
        d = mujoco.MjData(m)
        renderer = mujoco.Renderer(m, height, width)
        try:
            for t in sorted(set(range(0, len(traj), every)) | {len(traj) - 1}):
                mujoco.mj_setState(m, d, traj[t], STATE_SPEC)
                mujoco.mj_forward(m, d)
                renderer.update_scene(d, camera=cam, scene_option=option)
                out.append((phase, t, renderer.render().copy()))
        finally:
            renderer.close()
    return out


def _caption(image, text: str):
    from PIL import Image, ImageDraw

    img = Image.fromarray(image)
    draw = ImageDraw.Draw(img)
    draw.rectangle([0, 0, img.width, 18], fill=(0, 0, 0))
    draw.text((6, 3), text, fill=(255, 255, 255))
    return img


def write_gif(shots, path: Path, title: str, outcome_text: str, ms: int = 50) -> None:
    images = [_caption(img, f"{title} | {phase}, step {t}"
                       + (f" | {outcome_text}" if phase == PHASES[-1] else ""))
              for phase, t, img in shots]
    images += [images[-1]] * 20   # hold the end
    images[0].save(path, save_all=True, append_images=images[1:], duration=ms, loop=0,
                   optimize=True)


def write_png(shots, path: Path, moments: dict[str, tuple[str, int]], title: str) -> None:
    """A row of the shots nearest to each named moment {label: (phase, step)}."""
    from PIL import Image

    panels = []
    for label, (phase, step) in moments.items():
        mine = [s for s in shots if s[0] == phase]
        _, t, img = min(mine, key=lambda s: abs(s[1] - step))
        panels.append(_caption(img, label))
    w, h = panels[0].size
    strip = Image.new("RGB", (w * len(panels), h + 20), (255, 255, 255))
    for i, p in enumerate(panels):
        strip.paste(p, (i * w, 20))
    from PIL import ImageDraw

    ImageDraw.Draw(strip).text((6, 4), title, fill=(0, 0, 0))
    strip.save(path)


def render_attempt(sim_cfg, scene, action_values, gif: Path | None, png: Path | None,
                   title: str, every: int = 6, size=(360, 240), key=None) -> dict:
    """Record one swipe and attempt and draw them; returns what it wrote and the outcome."""
    from flipbot_jax.env.outcome import MODES

    _, phases, sw, out = record_attempt(sim_cfg, scene, action_values, key)
    mode = MODES[int(np.asarray(out.mode)[0])]
    moved = int(np.asarray(out.sheets_moved)[0])
    outcome_text = f"{mode}: {moved} sheet(s) taken"
    shots = frames(phases, every, size)
    mo = sim_cfg.motion
    written = {}
    if gif is not None:
        write_gif(shots, gif, title, outcome_text)
        written["gif"] = str(gif)
    if png is not None:
        moments = {"settled": ("settle", mo.settle_steps - 1),
                   "pressed": ("swipe", mo.descend_steps + mo.inflate_steps),
                   "F/T read": ("swipe", mo.swipe_steps - 1),
                   "pushed": ("attempt", mo.move_steps + mo.flex_steps - 1),
                   f"held: {outcome_text}": ("attempt", mo.act_steps - 1)}
        write_png(shots, png, moments, title)
        written["png"] = str(png)
    ft = np.asarray(sw.obs.ft).round(3).tolist()
    return dict(written, mode=mode, sheets_moved=moved, frames=len(shots), ft=ft)


def main(argv=None) -> int:
    from flipbot_jax import cli
    from flipbot_jax.physics.config import SimConfig

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--scenario", default="book")
    ap.add_argument("--paper", default="printer", help="name or JSON paper file")
    ap.add_argument("--tilt", type=float, default=0.0)
    ap.add_argument("--page", type=int, default=0)
    ap.add_argument("--action", default="0,-2,0,1", metavar="X,Z,THETA,CLOSE",
                    help="grid values: mm, mm, deg, 0/1 (default 0,-2,0,1)")
    ap.add_argument("--gif", default="attempt.gif")
    ap.add_argument("--png", default="attempt.png")
    ap.add_argument("--every", type=int, default=6, help="physics steps between frames")
    ap.add_argument("--size", default="360x240", help="WIDTHxHEIGHT of a frame")
    cli.add_set_flag(ap, SimConfig(), prefix="sim.", what="simulator")
    args = ap.parse_args(argv)
    try:
        from flipbot_jax.evaluation.policies import fixed_policy
        from flipbot_jax.papers import load_paper
        from flipbot_jax.physics.scene import nominal_scene

        values = fixed_policy(args.action)(np.zeros((1, 1, 1)), None)[0]
        paper = load_paper(args.paper)
        scene = nominal_scene(args.scenario, paper, args.tilt, page=args.page)
        sim_cfg = cli.sim_config(args.set)
        width, height = (int(v) for v in args.size.lower().split("x"))
        if args.every < 1 or not (16 <= width <= 2048 and 16 <= height <= 2048):
            raise ValueError("--every must be >= 1 and --size within 16x16 .. 2048x2048")
    except ValueError as err:
        print(f"render: error: {err}", file=sys.stderr)
        return 2
    title = (f"{args.scenario}, {paper.name}, tilt {args.tilt:g} deg, page {args.page}, "
             f"action {args.action}")
    result = render_attempt(sim_cfg, scene, values, Path(args.gif), Path(args.png), title,
                            args.every, (width, height))
    print(json.dumps(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
