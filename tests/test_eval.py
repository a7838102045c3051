"""The Flex&Flip baseline, eval.py's table outputs, reproducibility and bad input, the protocol
lanes, and the benchmarks' flags."""

import csv
import json
from pathlib import Path
from typing import NamedTuple

import numpy as np
import pytest

import eval as eval_cli
from flipbot_jax.evaluation.flexflip import FlexFlipModel, flexflip_surface_policy
from flipbot_jax.papers import COATED, PLASTIC, PRINTER
from flipbot_jax.physics.config import SimConfig

# the eval runs compile the same C programs: one worker (pytest-xdist --dist loadgroup)
pytestmark = pytest.mark.xdist_group("c_physics")


def test_surface_flexflip_presses_deeper_for_thicker_paper_and_ignores_sensors():
    model = FlexFlipModel()
    forces = [model.push_force(p.thickness_mm) for p in (COATED, PRINTER, PLASTIC)]
    assert forces[0] < forces[1] < forces[2]
    z = [model.action(p.thickness_mm)[1] for p in (COATED, PRINTER, PLASTIC)]
    assert z[0] > z[1] > z[2] and z[1] == -model.calibration_depth_mm
    policy = flexflip_surface_policy(PRINTER)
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
    assert [r["attempts"] for r in first] == [4, 4]   # 4 single attempts shared over 2 copies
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
    (["--segments", "0"], "--segments"),
    (["--segments", "40", "--scenario", "box"], "--segments"),
    (["--set", "sim.solver.ls_iterations=0"], "ls_iterations"),
    (["--set", "sim.no_such=1"], "sim.no_such"),
    (["--set", "num_envs=4"], "sim.*"),
    (["--backend", "cuda"], "backend"),
    (["--nuisance", "depth_precision_m=nan"], "depth_precision_m"),
    (["--nuisance", "depth_noise=0.001"], "nuisance.depth_noise"),
    (["--nuisance-scale", "-1"], "nuisance scale"),
    (["--no-nuisance", "--nuisance-scale", "2"], "--no-nuisance"),
    (["--flexflip", "closed"], "--flexflip"),
])
def test_bad_arguments_name_the_problem(capsys, tmp_path, args, message):
    try:
        rc = eval_cli.main(args + ["--out", str(tmp_path)])
    except SystemExit as exit_:   # argparse's own refusals
        rc = exit_.code
    assert rc == 2
    assert message in capsys.readouterr().err


def test_eval_help_lists_the_sim_keys():
    text = eval_cli.parser().format_help()
    for key in ("sim.backend", "sim.geometry.n_links", "sim.solver.iterations",
                "sim.camera.depth_unit_m"):
        assert key in text, key


class _Obs(NamedTuple):
    depth: np.ndarray
    ft: np.ndarray


class _Swipe(NamedTuple):
    obs: _Obs


class _State(NamedTuple):
    swipe: _Swipe
    page: np.ndarray
    n_pages: np.ndarray
    single: np.ndarray


class _Info(NamedTuple):
    reward: np.ndarray
    duration_s: np.ndarray
    stack_done: np.ndarray
    page: np.ndarray           # of the attempt just made
    sheets_moved: np.ndarray


def _counting_physics():
    """Stand-in physics: an action with z > 0 (unit) takes one sheet, else none; a stack is done
    when three sheets are left, as in the env. Lets the lane bookkeeping be checked exactly."""
    from flipbot_jax.env.actions import ActionGrid

    def obs(n):
        return _Swipe(_Obs(np.zeros((n, 60, 60)), np.zeros((n, 6))))

    def reset_to(scenes, key):
        n = len(scenes.page)
        return _State(obs(n), np.asarray(scenes.page), np.asarray(scenes.n_pages),
                      np.asarray(scenes.scenario) == 2)

    def step(state, action):
        moved = (action[:, 1] > 0).astype(int)
        page = np.where(state.single, state.page, state.page + moved)
        done = ~state.single & (state.n_pages - page <= 3)
        info = _Info(moved, np.full(len(page), 10.0), done, state.page, moved)
        return state._replace(page=np.where(done, 0, page)), info

    return reset_to, step, ActionGrid()


def test_table_lanes_finish_each_protocol_on_its_own():
    """Every (method, scene) of a table runs as lanes of one batch: each lane's protocol ends on
    its own terms, finished lanes stop counting, and one policy is called once per step."""
    from flipbot_jax.evaluation.protocols import run_protocols

    calls = []

    def take_one(depth, ft):
        calls.append(len(depth))
        return np.tile([0.0, 3.0, 0.0, 1.0], (len(depth), 1))

    def take_none(depth, ft):
        return np.tile([0.0, -6.0, 0.0, 1.0], (len(depth), 1))

    jobs = [("good", take_one, "book", PRINTER, 0.0), ("good", take_one, "single", COATED, 30.0),
            ("bad", take_none, "box", PLASTIC, 60.0)]
    done = []
    res = run_protocols(jobs, SimConfig(), seed=0, single_attempts=7, batch=2,
                        physics=_counting_physics(), on_done=lambda j, r: done.append(j))
    assert [(r.method, r.scenario, r.paper, r.tilt) for r in res] == [
        ("good", "book", "printer", 0.0), ("good", "single", "coated", 30.0),
        ("bad", "box", "plastic", 60.0)]
    book, single, box = res
    assert (book.attempts, book.successes) == (2 * 57, 2 * 57)   # 60 pages, 3 stay dynamic
    assert (single.attempts, single.successes) == (2 * 4, 2 * 4)   # 7 shared over 2 copies
    assert (box.attempts, box.successes) == (2 * 160, 0)           # the 4 x 40 attempt cap
    assert book.robot_s == pytest.approx(10.0 * book.attempts)
    assert sorted(done) == [0, 1, 2] and done[0] == 1               # the short protocol first
    assert set(calls) == {4}                                        # both 'good' jobs, one call


def test_page_ranges_split_a_stack_and_its_attempt_limit():
    from flipbot_jax.evaluation.protocols import page_ranges

    assert page_ranges("book", 1, 3) == [(0, 57, 240)]          # the whole book, as before
    ranges = page_ranges("box", 3, 3)
    assert [(a, b) for a, b, _ in ranges] == [(0, 12), (12, 24), (24, 37)]
    assert [lim for *_, lim in ranges] == [52, 52, 57]           # 160 shared by the pages
    for bad in (0, 58, 2.5):
        with pytest.raises(ValueError, match="segments"):
            page_ranges("book", bad, 3)
    with pytest.raises(ValueError, match="single"):
        page_ranges("single", 2, 3)


def test_protocol_lanes_share_the_single_scenes_attempts_over_all_copies():
    from flipbot_jax.evaluation.protocols import protocol_lanes

    assert protocol_lanes("single", 2, 1, 100, 3) == [(0, 1, 50)] * 2      # as before ranges
    assert protocol_lanes("single", 2, 6, 100, 3) == [(0, 1, 9)] * 12
    assert protocol_lanes("book", 2, 2, 100, 3) == [(0, 28, 118), (28, 57, 123)] * 2
    with pytest.raises(ValueError, match="segments"):
        protocol_lanes("single", 2, 0, 100, 3)


def test_page_ranges_flip_every_page_once_and_share_the_single_attempts():
    """A book flipped as 4 ranges side by side makes the attempts of the whole book (one sheet
    a time), each range's lane starts at its first page, and the single scene's attempts are
    shared over batch x segments lanes; a failing policy uses the whole book's attempt cap."""
    from flipbot_jax.evaluation.protocols import page_ranges, run_protocols

    starts = []
    reset_to, step, grid = _counting_physics()

    def reset_spy(scenes, key):
        starts.append(np.asarray(scenes.page).tolist())
        return reset_to(scenes, key)

    def take_one(depth, ft):
        return np.tile([0.0, 3.0, 0.0, 1.0], (len(depth), 1))

    def take_none(depth, ft):
        return np.tile([0.0, -6.0, 0.0, 1.0], (len(depth), 1))

    jobs = [("good", take_one, "book", PRINTER, 0.0), ("good", take_one, "single", COATED, 0.0),
            ("bad", take_none, "book", PRINTER, 30.0)]
    book, single, bad = run_protocols(jobs, SimConfig(), seed=0, single_attempts=17, batch=2,
                                      segments=4, physics=(reset_spy, step, grid))
    assert (book.attempts, book.successes) == (2 * 57, 2 * 57)
    assert starts == [[0, 14, 28, 42] * 2 + [0] * 8 + [0, 14, 28, 42] * 2]
    assert single.attempts == 8 * 3                                 # 17 over 8 lanes
    cap = sum(limit for *_, limit in page_ranges("book", 4, 3))     # 4 a page, rounded up
    assert (bad.attempts, bad.successes) == (2 * cap, 0) and cap == 241


@pytest.mark.parametrize("attempts", [1, 7, 50, 100, 200, 480])
def test_wilson_interval_holds_the_rate_at_both_ends(attempts):
    from flipbot_jax.evaluation.protocols import SceneResult

    for successes in (0, attempts // 3, attempts):
        r = SceneResult("single", "printer", 0.0, "flipbot", attempts, successes, 1.0, 0.0)
        lo, hi = r.wilson()
        assert 0.0 <= lo <= r.sr <= hi <= 1.0
        if successes == attempts:
            assert hi == 1.0 and lo < 1.0


def _bench(name):
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "bench" / f"{name}.py"
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_ranking_summary_counts_the_paper_order_per_table_and_on_the_mean(tmp_path):
    """Two tables of two book tilts: the order holds where Flipbot >= w/o prop >= Flex&Flip;
    bench/table_summary.py lends a table without Flex&Flip the other table's rows."""
    from flipbot_jax.evaluation.table import read_csv, ranking_summary, write_csv

    def rows(srs):   # {(paper, tilt, method): sr}
        return [dict(scenario="book", paper=p, tilt=t, method=m, physics="c", sr=v, sr_low=0.0,
                     sr_high=1.0, pph=300.0 * v, attempts=100) for (p, t, m), v in srs.items()]

    a = {("printer", 0.0, "flipbot"): 1.0, ("printer", 0.0, "flipbot_no_prop"): 0.9,
         ("printer", 0.0, "flexflip"): 0.8, ("coated", 0.0, "flipbot"): 0.7,
         ("coated", 0.0, "flipbot_no_prop"): 0.9, ("coated", 0.0, "flexflip"): 0.5}
    b = dict(a) | {("coated", 0.0, "flipbot"): 0.9}
    write_csv(rows(a), tmp_path / "a.csv")
    write_csv(rows({k: v for k, v in b.items() if k[2] != "flexflip"}), tmp_path / "b.csv")
    tables = _bench("table_summary").fill_untrained([read_csv(tmp_path / n) for n in ("a.csv", "b.csv")])
    got = ranking_summary(tables)
    assert got["scenes"] == 2
    assert [t["order_holds"] for t in got["per_table"]] == [1, 2]
    assert got["per_table"][0]["order_fails"] == [["book", "coated", 0.0]]
    assert got["mean"]["order_holds"] == 1 and got["mean"]["pairs"]["flipbot>=flipbot_no_prop"] == 1
    gap = got["per_table"][0]["largest_book_zero_shot_gap"]
    assert gap["paper"] == "coated" and abs(gap["points"] - 30.0) < 1e-9
    assert abs(got["mean"]["scenario_means"]["book"]["flipbot"] - 90.0) < 1e-9
    (tmp_path / "bad.csv").write_text("scenario,paper\nbook,printer\n")
    with pytest.raises(ValueError, match="tilt"):
        read_csv(tmp_path / "bad.csv")


def test_tables_are_read_beside_the_papers_table_iii(tmp_path):
    """The robot's Table III: the paper's ranking holds on its 27 scenes, its scenario means are
    the paper's (book Flipbot 84.9%), a summary of the book scenes counts it beside the
    simulated tables, and a written table shows the robot's rates under the simulated ones."""
    from flipbot_jax.evaluation.robot_table import ROBOT_SR
    from flipbot_jax.evaluation.table import ranking_summary, write_all

    assert len(ROBOT_SR) == 81
    rows = [dict(scenario=s, paper=p, tilt=t, method=m, physics="c", sr=0.5, sr_low=0.4,
                 sr_high=0.6, pph=150.0, attempts=10, run=k if m != "flexflip" else "")
            for (s, p, t, m) in ROBOT_SR if s == "book" for k in (0, 1)]
    rows = list({(r["paper"], r["tilt"], r["method"], r["run"]): r for r in rows}.values())
    paths = write_all(rows, tmp_path)
    robot = ranking_summary([[r for r in rows if r["run"] in ("", 0)]])["robot"]
    assert robot["order_holds"] == 9 and robot["order_fails"] == []
    assert abs(robot["scenario_means"]["book"]["flipbot"] - 84.888) < 0.01
    text = (tmp_path / "table.md").read_text()
    assert "## The robot" in text and "| 0 | Flipbot | 94% | 96% | 82% |" in text
    assert Path(paths["chart"]).stat().st_size > 0


def test_zero_shot_gap_is_the_largest_printer_gap_at_one_tilt():
    """The gap of one evaluation (table.largest_zero_shot_gap, which ranking_summary uses) is the
    largest printer SR minus an unseen paper's at the same tilt."""
    from flipbot_jax.evaluation.table import largest_zero_shot_gap

    sr = {("printer", 0.0): 100.0, ("printer", 60.0): 90.0, ("coated", 0.0): 95.0,
          ("coated", 60.0): 70.0, ("plastic", 0.0): 85.0}
    assert largest_zero_shot_gap(sr) == dict(points=20.0, paper="coated", tilt=60.0)
    assert largest_zero_shot_gap({("coated", 0.0): 90.0}) is None


def test_bench_set_flag_names_what_is_wrong():
    """--set sim.KEY=VALUE on the benchmarks (bench/common.py) sets the simulator as train.py
    and eval.py do; an unknown key, a non-sim key or a bad value stops with it named."""
    common = _bench("common")
    landscape = _bench("action_landscape")
    cfg = common.sim_config(landscape.parse_args(
        ["--backend", "c", "--set", "sim.geometry.n_links=8", "--set",
         "sim.motion.hold_steps=90"]), max_batch=64)
    assert (cfg.backend, cfg.geometry.n_links, cfg.motion.hold_steps, cfg.warp.max_batch) == (
        "c", 8, 90, 64)
    for item, why in (("sim.geometry.n_link=8", "sim.geometry.n_link"),
                      ("num_envs=8", "num_envs"), ("sim.geometry.n_links=0", "n_links")):
        with pytest.raises(SystemExit, match=why):
            common.sim_config(landscape.parse_args(["--set", item]))
    with pytest.raises(SystemExit):
        landscape.parse_args(["--z-offsets-um=-0.1,0,0.1", "--table"])


def test_landscape_runs_every_action_on_a_backend_against_the_reference(capsys):
    """bench/action_landscape.py on the coarse grid, C MuJoCo at the model's own solver against
    the reference at 100 / 50: counts, the agreement and the disagreements it lists."""
    script = _bench("action_landscape")
    script.main(["--backend", "c", "--closed-only", "--coarse", "--json"])
    out = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert out["n_actions"] == 78 and sum(out["backend"]["counts"].values()) == 78
    assert out["agreement"] == 1.0 and out["disagreements"] == []   # converged at 16 / 10
    assert out["backend"]["counts"]["one"] > 0 and out["reference"]["counts"]["several"] > 0
    assert out["settings"]["solver_iterations"] == 16
    assert out["reference_settings"]["solver_iterations"] == 100


def test_env_breakdown_names_what_is_wrong_with_its_arguments():
    """bench/env_breakdown.py refuses an unknown part or a batch below one before it builds
    anything."""
    script = _bench("env_breakdown")
    with pytest.raises(SystemExit, match=r"--parts: unknown \['swipes'\]"):
        script.main(["--parts", "swipe,swipes"])
    with pytest.raises(SystemExit, match="--batch and --repeats must be positive"):
        script.main(["--batch", "0"])


@pytest.mark.parametrize("text, why", [("0,0.1", "odd number"), ("-0.1,0,0.1,0.2", "odd number"),
                                       ("0,0,0.1", "repeats"), ("a,b,c", "comma-separated"),
                                       ("-0.1,0,nan", "finite"), ("-2000,0,1", "finite")])
def test_landscape_spread_refuses_offsets_it_cannot_use(text, why, capsys):
    """bench/action_landscape.py names a bad --z-offsets-um before it builds anything."""
    script = _bench("action_landscape")
    with pytest.raises(SystemExit):
        script.parse_args([f"--z-offsets-um={text}"])
    assert why in capsys.readouterr().err


def test_landscape_spread_figures():
    """Per-offset, self and median-outcome agreement from outcome classes: two actions of
    four flip with the offset on the backend and one on the reference; the medians agree."""
    script = _bench("action_landscape")
    mjx = [np.array(v) for v in ([0, 1, 2, 1], [0, 1, 1, 1], [0, 0, 2, 1])]
    c = [np.array(v) for v in ([0, 1, 2, 1], [0, 1, 2, 2], [0, 1, 2, 1])]
    out = script.spread(mjx, c)
    assert out["per_offset_agreement"] == [1.0, 0.5, 0.75]
    assert out["agreement"] == {"min": 0.5, "mean": 0.75, "max": 1.0}
    assert out["self_agreement"]["backend"] == {"min": 0.5, "mean": pytest.approx(2 / 3)}
    assert out["self_agreement"]["reference"] == {"min": 0.75, "mean": pytest.approx(5 / 6)}
    assert out["median_outcome_agreement"] == 1.0
    assert out["unsettled_actions"] == {"backend": 2, "reference": 1, "either": 3}
    # the middle offset parts on the last two actions, both unsettled
    assert out["middle_offset_disagreements"] == {"all": 2, "unsettled_in_either": 2}
    np.testing.assert_array_equal(script.outcome_class([0, 1, 3, 5]), [0, 1, 2, 2])


def test_kernel_account_sums_a_traces_kernels_and_weights_ncus_throughput(tmp_path):
    """bench/kernel_account.py on a made-up Perfetto trace (two kernels on a GPU stream, one
    overlapping, a host event left out) and an ncu CSV of one of them."""
    import gzip

    script = _bench("kernel_account")
    events = [dict(ph="M", pid=1, name="process_name", args=dict(name="/device:GPU:0")),
              dict(ph="M", pid=1, tid=7, name="thread_name", args=dict(name="Stream #7")),
              dict(ph="M", pid=2, name="process_name", args=dict(name="/host:CPU")),
              dict(ph="M", pid=2, tid=3, name="thread_name", args=dict(name="python")),
              dict(ph="X", pid=1, tid=7, ts=0.0, dur=60.0, name="solve"),
              dict(ph="X", pid=1, tid=7, ts=50.0, dur=20.0, name="solve"),
              dict(ph="X", pid=1, tid=7, ts=90.0, dur=10.0, name="narrow"),
              dict(ph="X", pid=2, tid=3, ts=0.0, dur=500.0, name="host work")]
    folder = tmp_path / "trace" / "plugins" / "profile" / "run"
    folder.mkdir(parents=True)
    with gzip.open(folder / "perfetto_trace.json.gz", "wt") as f:
        json.dump(dict(traceEvents=events), f)
    metrics = list(script.NCU_METRICS)
    csv_text = "\n".join([
        "==PROF== Connected to process",
        ",".join(f'"{c}"' for c in ["ID", "Kernel Name", *metrics]),
        ",".join(['""', '""', *['"%"'] * len(metrics)]),
        ",".join(f'"{c}"' for c in ["0", "solve", "5000", "2.0", "10", "20.0", "25", "16384"]),
        ",".join(f'"{c}"' for c in ["1", "solve", "5000", "4.0", "10", "20.0", "25", "16384"])])
    (tmp_path / "ncu.csv").write_text(csv_text + "\n")
    out = script.account(tmp_path / "trace", tmp_path / "ncu.csv")
    assert out["launches"] == 3 and out["distinct_kernels"] == 2
    assert out["span_ms"] == pytest.approx(0.1) and out["busy_ms"] == pytest.approx(0.08)
    solve = out["top"][0]
    assert solve["kernel"] == "solve" and solve["launches"] == 2 and solve["ncu_launches"] == 2
    assert solve["total_ms"] == pytest.approx(0.08) and solve["sm_pct"] == 20.0
    assert out["ncu"]["trace_time_covered"] == pytest.approx(80 / 90)   # of kernel time
    assert out["ncu"]["time_weighted_sm_pct"] == pytest.approx(20.0)
