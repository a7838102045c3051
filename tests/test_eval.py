"""The Flex&Flip baseline, eval.py's table outputs, reproducibility and bad input."""

import csv
import json

import numpy as np
import pytest

import eval as eval_cli
from flipbot_jax.flexflip import FlexFlipModel, flexflip_policy
from flipbot_jax.papers import COATED, PLASTIC, PRINTER


def test_flexflip_presses_deeper_for_thicker_paper_and_ignores_sensors():
    model = FlexFlipModel()
    forces = [model.push_force(p.thickness_mm) for p in (COATED, PRINTER, PLASTIC)]
    assert forces[0] < forces[1] < forces[2]
    z = [model.action(p.thickness_mm)[1] for p in (COATED, PRINTER, PLASTIC)]
    assert z[0] > z[1] > z[2] and z[1] == -model.calibration_depth_mm
    policy = flexflip_policy(PRINTER)
    rng = np.random.default_rng(0)
    a = policy(rng.uniform(0.2, 0.3, (3, 60, 60)), rng.normal(size=(3, 6)))
    b = policy(np.zeros((3, 60, 60)), np.zeros((3, 6)))
    np.testing.assert_array_equal(a, b)
    assert a.shape == (3, 4) and (a[:, 3] == 1).all()


def run_eval(capsys, out, *extra):
    args = ["--scenario", "single", "--paper", "printer", "--paper", "plastic", "--tilt", "30",
            "--single-attempts", "4", "--batch", "2", "--seed", "3", "--out", str(out), "--json"]
    assert eval_cli.main(args + list(extra)) == 0
    return json.loads(capsys.readouterr().out.strip().splitlines()[-1])


def test_same_seed_same_table_and_outputs(capsys, tmp_path):
    first = run_eval(capsys, tmp_path / "a")
    second = run_eval(capsys, tmp_path / "b")
    assert [r["method"] for r in first] == ["flexflip", "flexflip"]
    for r, s in zip(first, second):
        assert {k: r[k] for k in ("scenario", "paper", "tilt", "sr", "sr_low", "sr_high",
                                  "attempts")} == \
               {k: s[k] for k in ("scenario", "paper", "tilt", "sr", "sr_low", "sr_high",
                                  "attempts")}
        # PPH adds the measured (wall-clock) inference time: equal to well under a percent
        assert r["pph"] == pytest.approx(s["pph"], rel=1e-3)
    md = (tmp_path / "a" / "table.md").read_text()
    assert "Flex&Flip" in md and "single printer" in md and "| 30 |" in md
    with (tmp_path / "a" / "table.csv").open() as f:
        assert len(list(csv.DictReader(f))) == 2
    assert (tmp_path / "a" / "table.png").stat().st_size > 1000


@pytest.mark.parametrize("args, message", [
    (["--paper", "cardboard"], "unknown paper"),
    (["--tilt", "80"], "tilt"),
    (["--scenario", "shelf"], "scenario"),
    (["--no-flexflip"], "nothing to evaluate"),
    (["--fixed-action", "1,2"], "fixed-action"),
    (["--batch", "0"], "batch"),
])
def test_bad_arguments_name_the_problem(capsys, tmp_path, args, message):
    assert eval_cli.main(args + ["--out", str(tmp_path)]) == 2
    assert message in capsys.readouterr().err
