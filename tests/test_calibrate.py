"""Simulated swipe logs: any paper's swipes in the robot's log format, read back by the same
checks as a robot's."""

import numpy as np
import pytest

from flipbot_jax import calibrate
from flipbot_jax.export.swipe_log import read_log

pytestmark = pytest.mark.xdist_group("c_physics")


def test_simulated_log_reads_back_as_a_robots(tmp_path):
    assert calibrate.main(["simulate", "coated", "--scenario", "book", "--tilt", "30",
                           "--swipes", "2", "--seed", "1", "--out", str(tmp_path)]) == 0
    header, swipes = read_log(tmp_path / "swipes.jsonl", min_swipes=2)
    assert header["paper"] == "coated" and header["ft_rate_hz"] == pytest.approx(1000.0)
    for s in swipes:
        assert s["scenario"] == "book" and s["tilt_deg"] == 30.0 and 0 <= s["page"] < 57
        values, z = s["ft"]["values"], np.asarray(s["commanded"]["z_m"])
        assert values.shape == (280, 6) and len(z) == 280
        assert z[-1] < z[0] and z[-1] > s["surface_m"] - 0.01   # pressed onto the surface
        # the readings move through the touch (the descent's inertia, then the hold's contact)
        assert np.abs(values[:30].mean(0) - values[-30:].mean(0)).max() > 0.05
    # the same command again: the log exists and is never overwritten
    assert calibrate.main(["simulate", "coated", "--swipes", "1", "--out", str(tmp_path)]) == 2


def test_a_second_press_follows_its_swipe_deeper_from_the_same_look(tmp_path):
    """`--probe-press 1`: each swipe then its second press, one spot, one surface; the same
    descent, the hold 1 mm lower, and the finger pressing harder there."""
    from flipbot_jax.physics.motion import MotionConfig

    assert calibrate.main(["simulate", "plastic", "--swipes", "2", "--seed", "0",
                           "--probe-press", "1.0", "--out", str(tmp_path)]) == 0
    _, swipes = read_log(tmp_path / "swipes.jsonl", min_swipes=4)
    mo = MotionConfig()
    for first, second in zip(swipes[::2], swipes[1::2]):
        assert first["spot"] == second["spot"] and first["surface_m"] == second["surface_m"]
        z1, z2 = (np.asarray(s["commanded"]["z_m"]) for s in (first, second))
        np.testing.assert_array_equal(z1[:mo.descend_steps], z2[:mo.descend_steps])
        np.testing.assert_allclose(z1[-mo.sense_steps:] - z2[-mo.sense_steps:], 1e-3,
                                   atol=1e-12)
        fz1, fz2 = (s["ft"]["values"][-mo.ft_average_steps:, 2].mean() for s in (first, second))
        assert fz2 < fz1 < 0   # pressing down: fz more negative
    assert swipes[0]["spot"] != swipes[2]["spot"]


def test_a_second_press_deeper_than_the_bound_is_refused():
    from flipbot_jax.physics import motion

    touch = np.zeros((motion.MotionConfig().swipe_steps, 3))
    for bad in (0.0, -1e-3, 0.01, float("nan"), True):
        with pytest.raises(ValueError, match="extra press"):
            motion.deeper_touch(touch, bad, motion.MotionConfig())


@pytest.mark.parametrize("args, message", [
    (["simulate", "cardboard", "--out", "X"], "unknown paper"),
    (["simulate", "printer", "--swipes", "0", "--out", "X"], "--swipes"),
    (["simulate", "printer", "--tilt", "80", "--out", "X"], "tilt"),
    (["simulate", "printer", "--scenario", "shelf", "--out", "X"], "scenario"),
    (["simulate", "printer", "--probe-press", "5", "--out", "X"], "extra press"),
])
def test_bad_arguments_are_refused(capsys, tmp_path, args, message):
    args = [a if a != "X" else str(tmp_path / "logs") for a in args]
    assert calibrate.main(args) == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "logs").exists()
