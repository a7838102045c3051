"""calibrate fit: bad logs refused before any replay, a short fit that writes a paper every
entry point accepts, and the paper format's calibration block."""

import json
import math

import numpy as np
import pytest

from flipbot_jax import calibrate
from flipbot_jax.calibrate.fit import MIN_SWIPES
from flipbot_jax.export.swipe_log import FORMAT
from flipbot_jax.papers import CALIBRATION_FORMAT, load_paper, paper_from_dict
from flipbot_jax.physics.motion import MotionConfig

pytestmark = pytest.mark.xdist_group("c_physics")
sysid = pytest.importorskip("mujoco.sysid", reason="calibrate fit needs the [sysid] extra")


def _log(path, swipes, paper="mine", fz=-0.3, commanded=None):
    """A log of `swipes` swipes with the simulator's own swipe parameters."""
    mo = MotionConfig()
    header = dict(format=FORMAT, units=dict(force="N", torque="N*m", length="m", time="s",
                                            angle="deg"), ft_frame="sensor", ft_rate_hz=100.0,
                  paper=paper)
    lines = [json.dumps(header)]
    for i in range(swipes):
        lines.append(json.dumps(dict(
            swipe=i, scenario="book", tilt_deg=0.0, page=i, surface_m=0.01,
            commanded=commanded or dict(tolerance_m=mo.tolerance_m, press_m=mo.swipe_press_m,
                                        rub_m=mo.rub_m),
            ft=dict(t_s=[0.1, 0.2], values=[[0.1, 0, fz, 0, 0, 0]] * 2))))
    path.write_text("\n".join(lines) + "\n")
    return path


@pytest.fixture(scope="module")
def fitted(tmp_path_factory):
    """Six simulated swipes of plastic, one short fit from coated paper."""
    tmp = tmp_path_factory.mktemp("fit")
    logs = calibrate.simulate("plastic", "book", 0.0, 6, 0, tmp / "logs")
    out = tmp / "mine.json"
    assert calibrate.main(["fit", str(logs), "--out", str(out), "--start", "coated",
                           "--max-iters", "4"]) == 0
    return out


def test_fit_writes_a_paper_that_loads_with_its_calibration_and_report(fitted):
    paper = load_paper(str(fitted))
    data = json.loads(fitted.read_text())
    cal = data["calibration"]
    assert cal["format"] == CALIBRATION_FORMAT and cal["swipes"] >= MIN_SWIPES
    assert set(cal["properties"]) == {"static_friction", "kinetic_friction",
                                      "youngs_modulus_gpa", "thickness_mm", "density_gsm"}
    for name, entry in cal["properties"].items():
        assert entry["value"] == getattr(paper, name)
        assert entry["interval_95"] is None or entry["interval_95"][0] <= entry["value"] <= \
            entry["interval_95"][1]
        if name == "thickness_mm" and entry["source"].startswith("measured"):
            assert entry["interval_95"] is not None   # from the surfaces over the pages
            continue
        if name in ("youngs_modulus_gpa", "density_gsm"):   # not fitted by default
            assert entry["interval_95"] is None and entry["source"].startswith("default")
            assert entry["value"] == getattr(load_paper("coated"), name)
            continue
        assert entry["source"].startswith("fit")
        if name != "static_friction":
            assert entry["interval_95"] is None and "not determined" in entry["source"]
    report = json.loads((fitted.parent / "mine.report.json").read_text())
    assert report["start"] == "coated" and len(report["measured"]) == report["swipes"]
    assert np.isfinite(report["residual_rms_sigma"])
    for ext in ("png", "html"):
        assert (fitted.parent / f"mine.report.{ext}").stat().st_size > 0
    assert not list(fitted.parent.glob(".tmp-*"))
    # the fit moved from its start towards the logged paper's F/T
    start = report["starts"]["coated"]
    assert start["residual_rms_sigma"] == report["residual_rms_sigma"] < start["initial_rms_sigma"]


def test_the_profile_interval_closes_where_the_residual_rises_and_opens_where_it_is_flat():
    from flipbot_jax.calibrate.fit import profile_interval

    xs = np.array([0.6, 0.8, 0.9, 1.0, 1.1, 1.25, 1.5])
    bowl = 100.0 * (xs - 1.0) ** 2               # threshold 1: crossings at 0.9 and 1.1
    value, low, high, open_low, open_high = profile_interval(xs, bowl, 1.0, 1.0, (0.2, 3.0))
    assert value == 1.0 and low == pytest.approx(0.9) and high == pytest.approx(1.1)
    assert not open_low and not open_high
    flat = np.where(xs < 0.9, 100.0 * (0.9 - xs), 0.0)   # flat from 0.9 up: "at least"
    value, low, high, open_low, open_high = profile_interval(xs, flat, 1.0, 1.0, (0.2, 3.0))
    assert high == 3.0 and open_high and not open_low and 0.8 < low < 0.9
    # the optimiser stopped outside the profile's interval: the value moves to its minimum
    shifted = 100.0 * (xs - 1.2) ** 2
    value, low, high, *_ = profile_interval(xs, shifted, 1.0, 1.0, (0.2, 3.0))
    assert low <= value <= high and value == pytest.approx(1.2)


def test_the_thickness_is_the_surfaces_slope_over_the_pages():
    """Two stacks (set-ups with their own depth bias) of 0.1 mm sheets: the slope is found,
    the biases do not leak into it, its interval covers it; single sheets or a few pages
    apart tell nothing."""
    from flipbot_jax.calibrate.fit import Swipes, thickness_from_surfaces

    rng = np.random.default_rng(0)
    page = np.tile(np.arange(0, 50, 5), 2)
    stack = np.repeat([0, 1], 10)
    surface = 0.012 - 1e-4 * page + np.where(stack, 7e-4, -4e-4) + rng.normal(0, 2e-4, 20)

    def swipes(scenario="book", pages=page):
        n = len(pages)
        return Swipes(paper="p", scenario=(scenario,) * n, tilt_deg=np.zeros(n), page=pages,
                      surface_m=surface[:n], touch=np.zeros((n, 1, 3)), ft=np.zeros((n, 2)),
                      sigma=np.ones(2), left_out=(), spot=np.arange(n), stack=stack[:n])

    got = thickness_from_surfaces(swipes())
    low, high = got["interval_mm"]
    assert low < 0.1 < high and high - low < 0.03 and got["value_mm"] == pytest.approx(0.1, 0.1)
    assert got["dof"] == 20 - 1 - 2 and got["pages"] == (0, 45)
    assert thickness_from_surfaces(swipes("single")) is None
    assert thickness_from_surfaces(swipes(pages=page % 5 + page // 25)) is None   # span < 10


def test_a_swipe_and_its_second_press_share_one_press_offset(tmp_path):
    logs = calibrate.simulate("plastic", "book", 0.0, 3, 1, tmp_path / "logs",
                              probe_press_m=1e-3)
    got = calibrate.fit([logs], starts=("plastic",), properties=("friction_scale",),
                        max_iters=1)
    rep = got["report"]
    spots = len(rep["press_offsets_m"])   # a swipe without contact is left out alone
    assert rep["swipes"] + len(rep["left_out"]) == 6 and spots <= 3 < rep["swipes"]
    # the friction, and the modulus and grammage refitted in its profile
    assert rep["friction_profile"]["dof"] == 2 * rep["swipes"] - spots - 3
    low, high = got["calibration"]["properties"]["static_friction"]["interval_95"]
    assert low <= got["paper"]["static_friction"] <= high


@pytest.mark.parametrize("case, message", [
    ("few", f"fit needs at least {MIN_SWIPES}"),
    ("papers", "one paper only"),
    ("no_contact", f"fit needs at least {MIN_SWIPES}"),
    ("parameters", "not the simulator's"),
    ("nan", "finite"),
])
def test_logs_a_fit_cannot_use_are_refused_and_nothing_is_written(tmp_path, capsys, case,
                                                                     message):
    a = tmp_path / "a.jsonl"
    if case == "few":
        logs = [_log(a, MIN_SWIPES - 1)]
    elif case == "papers":
        logs = [_log(a, MIN_SWIPES), _log(tmp_path / "b.jsonl", MIN_SWIPES, paper="other")]
    elif case == "no_contact":
        logs = [_log(a, MIN_SWIPES + 2, fz=0.0)]
    elif case == "parameters":
        logs = [_log(a, MIN_SWIPES, commanded=dict(press_m=0.5))]
    else:
        logs = [_log(a, MIN_SWIPES)]
        a.write_text(a.read_text().replace("0.1, 0, -0.3", "NaN, 0, -0.3", 1))
    out = tmp_path / "mine.json"
    assert calibrate.main(["fit", *map(str, logs), "--out", str(out)]) == 2
    assert message in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(p.name for p in logs)


def test_fit_arguments_are_checked(tmp_path, capsys):
    log = _log(tmp_path / "a.jsonl", MIN_SWIPES)
    assert calibrate.main(["fit", str(log), "--out", str(tmp_path / "o.json"),
                           "--properties", "colour"]) == 2
    assert "properties must be among" in capsys.readouterr().err
    (tmp_path / "o.json").write_text("{}")
    assert calibrate.main(["fit", str(log), "--out", str(tmp_path / "o.json")]) == 2
    assert "never overwritten" in capsys.readouterr().err


def test_paper_calibration_block_is_checked():
    base = dict(name="p", static_friction=0.4, kinetic_friction=0.3, youngs_modulus_gpa=3.0,
                density_gsm=100.0, thickness_mm=0.1)
    good = dict(format=CALIBRATION_FORMAT, properties=dict(
        static_friction=dict(value=0.4, interval_95=[0.38, 0.42], source="fit"),
        thickness_mm=dict(value=0.1, interval_95=None, source="start paper")))
    assert paper_from_dict(base | dict(calibration=good)).static_friction == 0.4
    for block, message in (
            (dict(good, format="other/9"), "format"),
            (dict(good, properties=dict(colour=dict(value=1, source="x"))), "not a paper property"),
            (dict(good, properties=dict(static_friction=dict(value=0.5, interval_95=None,
                                                            source="fit"))), "not the paper's"),
            (dict(good, properties=dict(static_friction=dict(value=0.4, interval_95=[0.5, 0.6],
                                                            source="fit"))), "interval_95")):
        with pytest.raises(ValueError, match=message):
            paper_from_dict(base | dict(calibration=block))
    with pytest.raises(ValueError, match="unknown field"):
        paper_from_dict(base | dict(colour="red"))


def test_the_profile_interval_ends_are_refined_to_the_profiles_own_crossings(monkeypatch):
    """A replay whose fx is linear in the friction gives an exactly parabolic profile: the
    refined interval's ends sit on the parabola's crossings of the threshold, which straight
    lines between the coarse grid's points would put well inside."""
    import importlib

    from scipy import stats

    fit_module = importlib.import_module("flipbot_jax.calibrate.fit")

    start = load_paper("printer")
    n, sigma = 20, 0.02
    c = 1.0 + 0.1 * np.arange(n)
    rng = np.random.default_rng(3)
    measured = np.stack([0.5 * c + rng.normal(0, sigma, n), c], axis=-1)
    swipes = fit_module.Swipes(
        paper="p", scenario=("book",) * n, tilt_deg=np.zeros(n), page=np.arange(n),
        surface_m=np.zeros(n), touch=np.zeros((n, 1, 3)), ft=measured,
        sigma=np.full(2, sigma), left_out=(), spot=np.arange(n), stack=np.zeros(n, int))

    def replay(papers, offsets):   # fx = mu c, fz = c (1 + offset): the offsets refit to 0
        mu = np.array([pp.static_friction for pp in papers])[:, None]
        return np.stack([mu * c, c * (1 + np.asarray(offsets))], axis=-1)

    best_mu = float(measured[:, 0] @ c / (c @ c))
    s_best = best_mu / start.static_friction
    ss_min = float((((best_mu * c - measured[:, 0]) / sigma) ** 2).sum())
    best = dict(start=start, values=dict(friction_scale=s_best, youngs_modulus_gpa=4.0,
                                         thickness_mm=0.1, density_gsm=80.0),
                bounds=fit_module._bounds(start), offsets=np.zeros(n),
                rms=float(np.sqrt(ss_min / (2 * n))))
    dof = 2 * n - n - 3   # the friction, the modulus and grammage refitted in the profile
    curvature = float(((start.static_friction * c / sigma) ** 2).sum())
    half = math.sqrt(stats.f.ppf(0.95, 1, dof) * ss_min / dof / curvature)

    def interval():
        got = fit_module.friction_profile(best, ["friction_scale"], replay, swipes, print)
        # the modulus and grammage are held by the fit: the value comes from the profile with
        # them held, on the same grid
        assert len(got["held_sum_sq"]) == len(got["held_scales"])
        return got["interval"], got["value"]

    (low, high), value = interval()
    assert value == pytest.approx(s_best) and low <= value <= high
    assert low == pytest.approx(s_best - half, abs=0.05 * half)
    assert high == pytest.approx(s_best + half, abs=0.05 * half)
    monkeypatch.setattr(fit_module, "PROFILE_REFINE_ROUNDS", 0)
    (coarse_low, coarse_high), _ = interval()   # the grid alone: ends well inside
    assert high - low > 2 * (coarse_high - coarse_low)
