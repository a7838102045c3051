"""The swipe log: what is written reads back, bad logs and bad readings are refused naming what
is wrong, and nothing half-written is kept."""

import json

import numpy as np
import pytest

from flipbot_jax.export import swipe_log as sl


def record(**change):
    rec = dict(scenario="book", tilt_deg=30.0, page=4, surface_m=0.0071,
               commanded=dict(tolerance_m=0.001, press_m=0.0015, rub_m=0.003),
               ft_t_s=[0.0, 0.01, 0.02], ft_values=np.zeros((3, 6)) + [0.1, 0, -0.2, 0, 0.01, 0])
    return rec | change


def test_written_log_reads_back(tmp_path):
    path = tmp_path / "log.jsonl"
    with sl.SwipeLog(path, ft_rate_hz=100.0, paper="mine") as log:
        log.record(**record())
        log.record(**record(page=5, commanded=dict(t_s=[0, 1], x_m=[0, -0.003], z_m=[0.02, 0.01])),
                   spot=7)
    header, swipes = sl.read_log(path, min_swipes=2)
    assert header["format"] == sl.FORMAT and header["paper"] == "mine"
    assert [s["page"] for s in swipes] == [4, 5] and swipes[0]["swipe"] == 0
    assert "spot" not in swipes[0] and swipes[1]["spot"] == 7
    np.testing.assert_allclose(swipes[0]["ft"]["values"][:, 2], -0.2)
    with pytest.raises(FileExistsError):   # a log is never overwritten
        sl.SwipeLog(path, ft_rate_hz=100.0)


@pytest.mark.parametrize("change, message", [
    (dict(ft_values=[[0.1, 0, float("nan"), 0, 0, 0]] * 3), "NaN or infinite"),
    (dict(ft_values=[[0.1, 0, float("inf"), 0, 0, 0]] * 3), "NaN or infinite"),
    (dict(ft_values=np.zeros((3, 5))), "shape"),
    (dict(ft_t_s=[0.0, 0.02, 0.01]), "increase"),
    (dict(ft_t_s=[0.0, 0.01]), "2 times"),
    (dict(scenario="shelf"), "scenario"),
    (dict(tilt_deg=float("nan")), "tilt_deg"),
    (dict(page=-1), "page"),
    (dict(commanded={}), "commanded"),
    (dict(commanded=dict(t_s=[0, 1], x_m=[0], z_m=[0, 1])), "length"),
    (dict(spot=-1), "spot"),
    (dict(spot=1.5), "spot"),
])
def test_bad_readings_are_refused_and_nothing_is_written(tmp_path, change, message):
    path = tmp_path / "log.jsonl"
    log = sl.SwipeLog(path, ft_rate_hz=100.0)
    with pytest.raises(sl.SwipeLogError, match=message):
        log.record(**record(**change))
    log.close()
    assert len(path.read_text().splitlines()) == 1   # the header only


def write_lines(path, header, *records):
    path.write_text("".join(json.dumps(x) + "\n" for x in (header,) + records))


def good_header():
    return dict(format=sl.FORMAT, units=dict(sl.UNITS), ft_frame="sensor", ft_rate_hz=100.0)


def good_record():
    return dict(swipe=0, scenario="box", tilt_deg=0.0, page=0, surface_m=0.004,
                commanded=dict(press_m=0.0015), ft=dict(t_s=[0.0], values=[[0.0] * 6]))


@pytest.mark.parametrize("header_change, message", [
    (dict(format="flipbot_jax.swipe_log/9"), "is not one this version reads"),
    (dict(units=dict(sl.UNITS, force="lbf")), "force in 'lbf'"),
    (dict(ft_frame="tool"), "frame 'tool'"),
    (dict(ft_rate_hz=0), "ft_rate_hz"),
])
def test_bad_headers_are_refused_naming_the_field(tmp_path, header_change, message):
    path = tmp_path / "log.jsonl"
    write_lines(path, good_header() | header_change, good_record())
    with pytest.raises(sl.SwipeLogError, match=message):
        sl.read_log(path)


def test_missing_fields_cut_lines_and_too_few_swipes(tmp_path):
    path = tmp_path / "log.jsonl"
    header = good_header()
    del header["ft_frame"]
    write_lines(path, header, good_record())
    with pytest.raises(sl.SwipeLogError, match="header lacks ft_frame"):
        sl.read_log(path)
    rec = good_record()
    del rec["surface_m"]
    write_lines(path, good_header(), rec)
    with pytest.raises(sl.SwipeLogError, match="swipe 0 lacks surface_m"):
        sl.read_log(path)
    write_lines(path, good_header(), good_record())
    path.write_text(path.read_text() + '{"swipe": 1, "scen')
    with pytest.raises(sl.SwipeLogError, match="line 3 is not JSON"):
        sl.read_log(path)
    write_lines(path, good_header(), good_record())
    with pytest.raises(sl.SwipeLogError, match="fewer than the 20 needed"):
        sl.read_log(path, min_swipes=20)
    with pytest.raises(sl.SwipeLogError, match="cannot read"):
        sl.read_log(tmp_path / "missing.jsonl")
