"""The Flex&Flip baseline, eval.py's table outputs, reproducibility and bad input."""

import csv
import json
import types
from typing import NamedTuple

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


def test_c_one_batch_same_seed_same_rows_and_one_scene_as_scene_by_scene(capsys, tmp_path,
                                                                        monkeypatch):
    """--c-one-batch runs the scenes as lanes of one batch: reproducible per seed, every scene
    reported in the table's order, and one scene alone gives what the default loop gives."""
    from flipbot_jax import evaluation

    batches = []
    one_batch = evaluation.run_protocols_c

    def counted(csim, jobs, *args, **kwargs):
        batches.append(len(jobs))
        return one_batch(csim, jobs, *args, **kwargs)

    monkeypatch.setattr(evaluation, "run_protocols_c", counted)

    def rows(out, *extra):
        return [{k: r[k] for k in ("scenario", "paper", "tilt", "method", "sr", "attempts")}
                for r in run_eval(capsys, tmp_path / out, *extra)]

    first = rows("a", "--c-one-batch")
    assert first == rows("b", "--c-one-batch")
    assert [(r["paper"], r["attempts"]) for r in first] == [("printer", 4), ("plastic", 4)]
    assert not (tmp_path / "a" / "rows_so_far.jsonl").exists()   # the table was written
    assert batches == [2, 2]   # both scenes in one call, each run

    def one_scene(out, *extra):
        args = ["--scenario", "single", "--paper", "coated", "--tilt", "60", "--batch", "2",
                "--single-attempts", "6", "--seed", "5", "--out", str(tmp_path / out), "--json"]
        assert eval_cli.main(args + list(extra)) == 0
        (row,) = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
        return {k: row[k] for k in ("sr", "sr_low", "attempts")}

    batches.clear()
    assert one_scene("c") == one_scene("d", "--c-one-batch")
    assert batches == [1, 1]   # scene by scene, then the flag's: one job each


def test_protocol_failures_traces_every_attempt_of_evals_row(capsys, tmp_path):
    """bench/protocol_failures.py runs a scene's protocol as eval.py does (same rate and
    attempts as its row) and accounts for every attempt by outcome, page and action."""
    (row, _) = run_eval(capsys, tmp_path)
    trace = _bench("protocol_failures")
    assert trace.main(["--flexflip", "--scenario", "single", "--paper", "printer", "--tilt",
                       "30", "--single-attempts", "4", "--batch", "2", "--seed", "3",
                       "--json"]) == 0
    report = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert (report["sr"], report["attempts"]) == (row["sr"], row["attempts"])
    assert sum(report["modes"].values()) == row["attempts"]
    assert report["modes"].get("success", 0) == round(row["sr"] * row["attempts"])
    [chosen] = report["most_chosen_actions"]   # Flex&Flip: one action for a paper
    assert sum(chosen["outcomes"].values()) == row["attempts"] and chosen["action"][3] == 1
    with pytest.raises(SystemExit):
        trace.parse_args(["--flexflip", "--batch", "0"])


@pytest.mark.parametrize("args, message", [
    (["--paper", "cardboard"], "unknown paper"),
    (["--tilt", "80"], "tilt"),
    (["--scenario", "shelf"], "scenario"),
    (["--no-flexflip"], "nothing to evaluate"),
    (["--fixed-action", "1,2"], "fixed-action"),
    (["--batch", "0"], "batch"),
    (["--segments", "0"], "--segments"),
    (["--segments", "40", "--scenario", "box"], "--segments"),
    (["--ls-iterations", "0"], "ls-iterations"),
    (["--pad-offset-mm", "nan"], "pad-offset-mm"),
    (["--pad-offset-mm", "-1"], "pad-offset-mm"),
])
def test_bad_arguments_name_the_problem(capsys, tmp_path, args, message):
    assert eval_cli.main(args + ["--out", str(tmp_path)]) == 2
    assert message in capsys.readouterr().err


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
    from flipbot_jax.actions import ActionGrid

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


def test_mjx_table_lanes_finish_each_protocol_on_its_own():
    """Every (method, scene) of a table runs as lanes of one batch: each lane's protocol ends on
    its own terms, finished lanes stop counting, and one policy is called once per step."""
    from flipbot_jax.evaluation import run_protocols_mjx

    calls = []

    def take_one(depth, ft):
        calls.append(len(depth))
        return np.tile([0.0, 3.0, 0.0, 1.0], (len(depth), 1))

    def take_none(depth, ft):
        return np.tile([0.0, -6.0, 0.0, 1.0], (len(depth), 1))

    jobs = [("good", take_one, "book", PRINTER, 0.0), ("good", take_one, "single", COATED, 30.0),
            ("bad", take_none, "box", PLASTIC, 60.0)]
    done = []
    res = run_protocols_mjx(jobs, seed=0, single_attempts=7, batch=2,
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
    from flipbot_jax.evaluation import page_ranges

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
    from flipbot_jax.evaluation import protocol_lanes

    assert protocol_lanes("single", 2, 1, 100, 3) == [(0, 1, 50)] * 2      # as before ranges
    assert protocol_lanes("single", 2, 6, 100, 3) == [(0, 1, 9)] * 12
    assert protocol_lanes("book", 2, 2, 100, 3) == [(0, 28, 118), (28, 57, 123)] * 2
    with pytest.raises(ValueError, match="segments"):
        protocol_lanes("single", 2, 0, 100, 3)


def test_mjx_page_ranges_flip_every_page_once_and_share_the_single_attempts():
    """A book flipped as 4 ranges side by side makes the attempts of the whole book (one sheet
    a time), each range's lane starts at its first page, and the single scene's attempts are
    shared over batch x segments lanes."""
    from flipbot_jax.evaluation import run_protocols_mjx

    starts = []
    reset_to, step, grid = _counting_physics()

    def reset_spy(scenes, key):
        starts.append(np.asarray(scenes.page).tolist())
        return reset_to(scenes, key)

    def take_one(depth, ft):
        return np.tile([0.0, 3.0, 0.0, 1.0], (len(depth), 1))

    jobs = [("good", take_one, "book", PRINTER, 0.0), ("good", take_one, "single", COATED, 0.0)]
    book, single = run_protocols_mjx(jobs, seed=0, single_attempts=17, batch=2, segments=4,
                                     physics=(reset_spy, step, grid))
    assert (book.attempts, book.successes) == (2 * 57, 2 * 57)
    assert starts == [[0, 14, 28, 42] * 2 + [0] * 8]
    assert single.attempts == 8 * 3                                 # 17 over 8 lanes


class _CountingCSimulator:
    """Stand-in for CSimulator: an action with z > 0 takes one sheet, else none."""

    class cfg:
        class geometry:
            n_sheets = 3

    def __init__(self):
        self.pages_seen = []

    def swipe(self, scenes, rng):
        self.pages_seen.append([int(sc.page) for sc in scenes])
        n = len(scenes)
        obs = {"depth": np.zeros((n, 60, 60)), "ft": np.zeros((n, 6))}
        return None, None, obs, None, np.zeros(n, bool)

    def attempt(self, models, scenes, states, ends, si):
        moved = (si[:, 1] > 0).astype(int)
        return types.SimpleNamespace(sheets_moved=moved, mode=np.where(moved == 1, 0, 1),
                                     duration_s=np.full(len(moved), 0.5))


@pytest.mark.parametrize("policy_z, expect", [(3.0, (2 * 57, 2 * 57)), (-6.0, (2 * 240, 0))])
def test_c_page_ranges_make_the_whole_books_attempts(policy_z, expect):
    """The C protocol with 3 page ranges per book: each lane starts at its range, a good policy
    flips every page once, and a failing one uses the whole book's attempt cap (4 a page)."""
    from flipbot_jax.evaluation import run_protocol

    csim = _CountingCSimulator()
    policy = lambda depth, ft: np.tile([0.0, policy_z, 0.0, 1.0], (len(depth), 1))
    res = run_protocol(csim, policy, "m", "book", PRINTER, 0.0, seed=0, batch=2, segments=3)
    assert csim.pages_seen[0] == [0, 19, 38] * 2
    assert (res.attempts, res.successes) == expect


def test_c_protocols_of_many_jobs_in_one_batch_count_each_job_alone():
    """Jobs batched as lanes of one C batch (and split into rollout calls of 5 lanes) give
    each job the attempts and successes it gets alone; each policy sees only its own lanes;
    on_done reports every job once."""
    from flipbot_jax.evaluation import run_protocol, run_protocols_c

    seen = {}

    def policy(z):
        def act(depth, ft):
            seen.setdefault(z, []).append(len(depth))
            return np.tile([0.0, z, 0.0, 1.0], (len(depth), 1))
        return act

    jobs = [("good", policy(3.0), "book", PRINTER, 0.0), ("bad", policy(-6.0), "book", PRINTER,
            30.0), ("single", policy(3.0), "single", PRINTER, 0.0)]
    alone = [run_protocol(_CountingCSimulator(), p, m, sc, pa, t, seed=0, batch=2, segments=3)
             for m, p, sc, pa, t in jobs]
    seen.clear()
    done = []
    together = run_protocols_c(_CountingCSimulator(), jobs, seed=0, batch=2, segments=3,
                               max_lanes=5, on_done=lambda j, r: done.append(j))
    assert [(r.method, r.tilt, r.attempts, r.successes) for r in together] == \
        [(r.method, r.tilt, r.attempts, r.successes) for r in alone]
    assert [(r.attempts, r.successes) for r in together[:2]] == [(2 * 57, 2 * 57), (2 * 240, 0)]
    assert sorted(done) == [0, 1, 2]
    assert max(n for calls in seen.values() for n in calls) <= 5
    with pytest.raises(ValueError, match="max_lanes"):
        run_protocols_c(_CountingCSimulator(), jobs, seed=0, max_lanes=0)


@pytest.mark.parametrize("attempts", [1, 7, 50, 100, 200, 480])
def test_wilson_interval_holds_the_rate_at_both_ends(attempts):
    from flipbot_jax.evaluation import SceneResult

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


def test_fixed_action_search_draws_protocol_states_and_parses_its_flags():
    """Stage 1 of the search: every book scene at pages spread over the flipped part of the
    book, each with its own calibration offset; the binomial rule and the action lists."""
    import math

    search = _bench("fixed_action_search")
    states, _ = search.stage1_states(4, seed=0, n_dynamic=3)
    assert len(states) == 9 * 4
    assert sorted({(p, t) for p, t, _, _ in states}) == sorted(
        (p, t) for p in ("printer", "coated", "plastic") for t in (0.0, 30.0, 60.0))
    assert [page for _, _, page, _ in states[:4]] == [0, 19, 37, 56]
    offsets = np.array([np.asarray(sc.pad_offset_m) for *_, sc in states])
    assert len(np.unique(offsets[:, 0])) == len(states) and np.abs(offsets).max() < 3e-3
    assert math.isclose(search.binomial_cdf(72, 72, 0.885), 1.0)
    assert math.isclose(search.binomial_cdf(1, 2, 0.5), 0.75)
    assert search.binomial_cdf(59, 72, 0.885) > 0.01 > search.binomial_cdf(52, 72, 0.885)
    assert search.action_list("-6,-4,1,1; 6,-4,0,1", "--exclude") == [(-6, -4, 1, 1),
                                                                      (6, -4, 0, 1)]
    for bad in ("-6,-4,1", "-6,-4,one,1"):
        with pytest.raises(SystemExit, match="--exclude"):
            search.action_list(bad, "--exclude")


def test_ranking_summary_counts_the_paper_order_per_table_and_on_the_mean(tmp_path):
    """Two tables of two book tilts: the order holds where Flipbot >= w/o prop >= Flex&Flip;
    bench/table_summary.py lends a table without Flex&Flip the other table's rows."""
    from flipbot_jax.table import read_csv, ranking_summary, write_csv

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


def test_zero_shot_seeds_takes_the_largest_printer_gap_at_one_tilt_and_names_bad_input(capsys):
    """The gap of one evaluation (table.largest_zero_shot_gap, which bench/zero_shot_seeds.py
    and ranking_summary share) is the largest printer SR minus an unseen paper's at the same
    tilt; the script names bad flags and run folders, rc 2, before any work."""
    from flipbot_jax.table import largest_zero_shot_gap

    script = _bench("zero_shot_seeds")
    sr = {("printer", 0.0): 100.0, ("printer", 60.0): 90.0, ("coated", 0.0): 95.0,
          ("coated", 60.0): 70.0, ("plastic", 0.0): 85.0}
    assert largest_zero_shot_gap(sr) == dict(points=20.0, paper="coated", tilt=60.0)
    assert largest_zero_shot_gap({("coated", 0.0): 90.0}) is None
    assert script.main(["runs/none", "--paper", "printer"]) == 2
    assert "other than printer" in capsys.readouterr().err
    assert script.main(["runs/none", "--eval-seeds", "0"]) == 2
    assert "--eval-seeds" in capsys.readouterr().err
    assert script.main(["/nonexistent/run"]) == 2
    assert "zero_shot_seeds.py: error" in capsys.readouterr().err


def test_env_breakdown_names_what_is_wrong_with_its_arguments():
    """bench/env_breakdown.py refuses an unknown part or a batch below one before it builds
    anything."""
    script = _bench("env_breakdown")
    with pytest.raises(SystemExit, match=r"--parts: unknown \['swipes'\]"):
        script.main(["--parts", "swipe,swipes"])
    with pytest.raises(SystemExit, match="--batch and --repeats must be positive"):
        script.main(["--batch", "0"])


@pytest.mark.parametrize("shift", ["nan", "2000"])
def test_solver_sensitivity_refuses_a_press_shift_it_cannot_apply(shift, capsys):
    """bench/solver_sensitivity.py names a non-finite or millimetre-sized --press-shift-um
    before it builds anything."""
    script = _bench("solver_sensitivity")
    with pytest.raises(SystemExit):
        script.main(["--press-shift-um", shift])
    assert "--press-shift-um must be finite and within 1000 um" in capsys.readouterr().err


@pytest.mark.parametrize("text, why", [("0,0.1", "odd number"), ("-0.1,0,0.1,0.2", "odd number"),
                                       ("0,0,0.1", "repeats"), ("a,b,c", "comma-separated"),
                                       ("-0.1,0,nan", "finite"), ("-2000,0,1", "finite")])
def test_agreement_spread_refuses_offsets_it_cannot_use(text, why, capsys):
    """bench/agreement_spread.py names a bad --z-offsets-um before it builds anything."""
    script = _bench("agreement_spread")
    with pytest.raises(SystemExit):
        script.main([f"--z-offsets-um={text}"])
    assert why in capsys.readouterr().err


def test_agreement_spread_refuses_landscape_flags_it_would_ignore(capsys):
    script = _bench("agreement_spread")
    with pytest.raises(SystemExit):
        script.main(["--table", "--physics=c"])
    assert "--physics, --table: not used here" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        script.main(["--c-only", "--impl=warp", "--repeats", "2"])
    assert "--impl, --repeats: not used with --c-only" in capsys.readouterr().err


def test_agreement_spread_figures():
    """Per-offset, self and median-outcome agreement from outcome classes: two actions of
    four flip with the offset in MJX and one in C; the medians agree on all four."""
    script = _bench("agreement_spread")
    mjx = [np.array(v) for v in ([0, 1, 2, 1], [0, 1, 1, 1], [0, 0, 2, 1])]
    c = [np.array(v) for v in ([0, 1, 2, 1], [0, 1, 2, 2], [0, 1, 2, 1])]
    out = script.spread(mjx, c)
    assert out["per_offset_agreement"] == [1.0, 0.5, 0.75]
    assert out["agreement"] == {"min": 0.5, "mean": 0.75, "max": 1.0}
    assert out["self_agreement"]["mjx"] == {"min": 0.5, "mean": pytest.approx(2 / 3)}
    assert out["self_agreement"]["c"] == {"min": 0.75, "mean": pytest.approx(5 / 6)}
    assert out["median_outcome_agreement"] == 1.0
    assert out["unsettled_actions"] == {"mjx": 2, "c": 1, "either": 3}
    # the middle offset parts on the last two actions, both unsettled
    assert out["middle_offset_disagreements"] == {"all": 2, "unsettled_in_either": 2}
    # --c-only reports one physics' figures alone, the same as its half of the pair's
    assert script.self_spread(c) == {"self_agreement": out["self_agreement"]["c"],
                                     "unsettled_actions": 1}
    np.testing.assert_array_equal(_bench("action_landscape").outcome_class([0, 1, 3, 5]),
                                  [0, 1, 2, 2])


def test_bench_geometry_flag_names_what_is_wrong():
    """--geometry (bench/env_throughput.py, bench/action_landscape.py, through
    bench/arglists.py) replaces StackGeometry fields; bad JSON, a non-object or an unknown field
    stops with the flag named; the landscape's other override flags alike."""
    from flipbot_jax.sim import SimConfig

    arglists = _bench("arglists")
    cfg = arglists.with_overrides(SimConfig(), geometry='{"n_links": 8}')
    assert cfg.geometry.n_links == 8 and cfg.geometry.n_sheets == SimConfig().geometry.n_sheets
    assert arglists.with_overrides(SimConfig(), geometry="{}") == SimConfig()
    for text, why in (("{n_links: 8}", "must be a JSON object"), ("[8]", "must be a JSON object"),
                      ('{"n_link": 8}', "unknown StackGeometry field")):
        with pytest.raises(SystemExit, match=why):
            arglists.with_overrides(SimConfig(), geometry=text)
    with pytest.raises(ValueError, match="n_links"):
        arglists.with_overrides(SimConfig(), geometry='{"n_links": 0}')
    with pytest.raises(SystemExit, match="--motion: unknown MotionConfig field"):
        arglists.with_overrides(SimConfig(), motion='{"settle": 3}')
    landscape = _bench("action_landscape")
    cfg = landscape.make_sim_config(landscape.parse_args(
        ["--geometry", '{"n_links": 7}', "--motion", '{"hold_steps": 90}',
         "--physics-config", '{"pad_stiffness": 300.0}', "--camera", '{"depth_unit_m": 0.0001}']))
    assert (cfg.geometry.n_links, cfg.motion.hold_steps, cfg.physics.pad_stiffness,
            cfg.camera.depth_unit_m) == (7, 90, 300.0, 0.0001)
