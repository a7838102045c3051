"""Pictures of a simulated attempt (flipbot_jax/render.py): drawn from the states the
environment's own swipe and attempt stepped through. Skipped where no OpenGL renders."""

import numpy as np
import pytest


def _gl_or_skip():
    from flipbot_jax.physics import mjcf   # (first: it picks a headless MUJOCO_GL)

    import mujoco

    try:
        m = mujoco.MjModel.from_xml_string(mjcf.build_xml())
        renderer = mujoco.Renderer(m, 16, 16)
        renderer.close()
    except Exception as err:   # no EGL / OSMesa here: nothing to draw with
        pytest.skip(f"no OpenGL renders on this machine (MUJOCO_GL): {err}")


def test_render_writes_a_gif_and_a_png_of_what_the_physics_did(tmp_path, capsys):
    """The recorded rollouts are the settle, the touch and the attempt, in that order and of
    their lengths; the picture moves; the outcome is the attempt's own."""
    _gl_or_skip()
    from PIL import Image

    from flipbot_jax import render
    from flipbot_jax.papers import PRINTER
    from flipbot_jax.physics.config import SimConfig
    from flipbot_jax.physics.motion import SHORT_MOTION
    from flipbot_jax.physics.scene import nominal_scene

    cfg = SimConfig(motion=SHORT_MOTION)
    scene = nominal_scene("book", PRINTER, 0.0)
    _, phases, _, out = render.record_attempt(cfg, scene, [0.0, -2.0, 0.0, 1.0])
    assert [(name, len(traj)) for name, _, traj in phases] == [
        ("settle", SHORT_MOTION.settle_steps), ("swipe", SHORT_MOTION.swipe_steps),
        ("attempt", SHORT_MOTION.act_steps)]
    result = render.render_attempt(cfg, scene, [0.0, -2.0, 0.0, 1.0], tmp_path / "a.gif",
                                   tmp_path / "a.png", "test", every=5, size=(96, 64))
    assert result["mode"] in ("success", "none", "several", "dropped")
    assert result["sheets_moved"] == int(np.asarray(out.sheets_moved)[0])
    gif = Image.open(tmp_path / "a.gif")
    assert gif.n_frames >= result["frames"] >= 10
    first, last = np.asarray(gif.convert("RGB")), None
    gif.seek(gif.n_frames - 1)
    last = np.asarray(gif.convert("RGB"))
    assert np.abs(first.astype(int) - last.astype(int)).mean() > 1.0   # the scene moved
    assert Image.open(tmp_path / "a.png").size == (5 * 96, 64 + 20)
    assert render.main(["--tilt", "90", "--gif", str(tmp_path / "b.gif")]) == 2
    assert "tilt" in capsys.readouterr().err
