"""The singulation landscape comes from the physics (C MuJoCo, float64): cheap enough for CI."""

import numpy as np
import pytest

from flipbot_jax import cmujoco, papers, scene
from flipbot_jax.sim import SimConfig, physics_variant


@pytest.fixture(scope="module")
def csim():
    return cmujoco.CSimulator(SimConfig(), solver_iterations=100, ls_iterations=50)


@pytest.fixture(scope="module")
def default_csim():
    """C MuJoCo at the model's own solver setting."""
    return cmujoco.CSimulator(SimConfig())


def sweep_z(csim, paper, tilt, x_mm, z_mm, scenario="book"):
    p = scene.nominal_scene(scenario, papers.load_paper(paper), tilt)
    models, states, obs, ends, div = csim.swipe([p], np.random.default_rng(0))
    assert not div.any()
    acts = np.array([[x_mm * 1e-3, z * 1e-3, 0.0, 1.0] for z in z_mm])
    n = len(acts)
    out = csim.attempt(models * n, [p] * n, np.repeat(states, n, 0), np.repeat(ends, n, 0), acts)
    assert not out.diverged.any()
    return out.sheets_moved, obs


@pytest.mark.xfail(strict=True, reason="known limitation (README): with each contact pair given "
                   "its own class's friction, a deeper press seldom takes a second sheet (coated "
                   "book, x -4 mm: z 3 / 1 / -2 mm take 0 / 1 / 1)")
def test_shallow_moves_nothing_band_takes_one_deep_takes_several(csim):
    moved, _ = sweep_z(csim, "coated", 0.0, -4.0, [3, 1, -2])
    assert moved.tolist() == [0, 1, 2]


def test_printer_band(csim):
    """Too shallow moves nothing; the band below takes one sheet (x 0 mm, z in mm)."""
    moved, _ = sweep_z(csim, "printer", 0.0, 0.0, [3, 2, -1, -2])
    assert moved[0] == 0 and moved[1] == 0
    assert (moved[2:] == 1).all()


def test_sheet_links_never_cross(csim):
    """No press pushes one sheet's link through the next: the sheet above lies on the thick
    bed of the one below (printer, x 0; -5 mm crossed the thin capsules before the beds)."""
    p = scene.nominal_scene("book", papers.PRINTER, 0.0)
    models, states, _, ends, _ = csim.swipe([p], np.random.default_rng(0))
    crossed = [csim.crossed_sheet_contacts(models[0], states[0], ends[0],
                                           np.array([0.0, z * 1e-3, 0.0, 1.0])) for z in (-5, -14)]
    assert crossed == [0, 0], crossed


def test_crossed_capsules_are_detected():
    """The detector itself, on the thin-capsule stack (no beds): a press in the band
    crosses nothing, the deep one does."""
    thin = cmujoco.CSimulator(physics_variant("thin_capsules"), solver_iterations=100,
                              ls_iterations=50)
    p = scene.nominal_scene("book", papers.PRINTER, 0.0)
    models, states, _, ends, _ = thin.swipe([p], np.random.default_rng(0))
    crossed = [thin.crossed_sheet_contacts(models[0], states[0], ends[0],
                                           np.array([0.0, z * 1e-3, 0.0, 1.0])) for z in (-2, -14)]
    assert crossed[0] == 0 and crossed[1] > 0, crossed


def coarse_closing_actions():
    """(78, 4) the closing actions of the coarse grid (x 3, z 13, theta 2), in SI units."""
    from flipbot_jax.actions import ActionGrid

    grid = ActionGrid(x_steps=3, theta_steps=2)
    return grid.physical(grid.all_values(closed_only=True))


def coarse_outcomes(sim, p):
    """(n,) sheets taken (0, 1, 2 = several) by every closing action of the coarse grid."""
    acts = coarse_closing_actions()
    models, states, _, ends, _ = sim.swipe([p], np.random.default_rng(0))
    n = len(acts)
    out = sim.attempt(models * n, [p] * n, np.repeat(states, n, 0), np.repeat(ends, n, 0), acts)
    return np.clip(out.sheets_moved, 0, 2)


def test_near_the_edge_shallow_moves_nothing_band_takes_one_deep_takes_several(csim):
    """With the pad reaching past the free edge (x +6 mm), printer paper: too shallow moves
    nothing, the band takes one sheet, a deep press takes the second sheet's edge too."""
    moved, _ = sweep_z(csim, "printer", 0.0, 6.0, [3, -1, -5])
    assert moved.tolist() == [0, 1, 2]


def full_grid_several(sim, paper, tilt):
    """(n,) bool: which closing actions of the whole default grid take several sheets."""
    from flipbot_jax.actions import ActionGrid

    grid = ActionGrid()
    out, _ = sim.every_action(scene.nominal_scene("book", papers.load_paper(paper), tilt),
                              grid.physical(grid.all_values(closed_only=True)),
                              np.random.default_rng(0))
    return out.sheets_moved >= 2


def test_several_only_below_the_surface_and_more_often_at_60_deg(csim):
    """Over the whole grid's 364 closing actions, printer paper takes several sheets only with
    the pad below the surface, and on more actions at 60 deg than at 0 (the paper's failure
    mode; measured 23 and 31, C MuJoCo 100 / 50)."""
    from flipbot_jax.actions import ActionGrid

    z_mm = ActionGrid().all_values(closed_only=True)[:, 1]
    several = {tilt: full_grid_several(csim, "printer", tilt) for tilt in (0.0, 60.0)}
    assert several[0.0].any() and (z_mm[several[0.0] | several[60.0]] < 0).all()
    assert several[60.0].sum() > several[0.0].sum(), {t: int(v.sum()) for t, v in
                                                       several.items()}


@pytest.mark.xfail(strict=True, reason="known limitation (README): the coarse grid's x -6 / 0 "
                   "/ +6 mm miss most of the takes that grow with tilt: printer takes several on "
                   "8 of its actions at 0 deg and 8 at 60 (the whole grid: 20 and 25; 6 links: 8 "
                   "and 7, 23 and 31); over a whole book's attempts a fixed action's do grow")
def test_multi_sheet_failures_grow_with_tilt(csim):
    """Over a coarse grid of closing actions, printer paper takes several sheets more often at
    60 deg than at 0 (the paper's failure mode)."""
    several = {}
    for tilt in (0.0, 60.0):
        p = scene.nominal_scene("book", papers.PRINTER, tilt)
        several[tilt] = int((coarse_outcomes(csim, p) >= 2).sum())
    assert several[60.0] > several[0.0], several


def test_a_fixed_actions_several_sheet_takes_grow_with_tilt(default_csim):
    """The paper's failure mode for one fixed action: over a whole printer book's protocol
    (pages 0-59, the attempts' calibration and sensor noise, C at the model's 16 / 10 as
    eval.py runs it), (+4, -4, 0, close) takes several sheets on a larger share of its
    attempts the steeper the tilt (measured: 8 / 110, 13 / 102 and 26 / 88 at 0 / 30 / 60 deg;
    with 6 links 27 / 145, 29 / 110 and 35 / 81)."""
    from eval import fixed_policy
    from flipbot_jax.evaluation import run_protocols_c
    from flipbot_jax.outcome import MODES

    policy = fixed_policy("4,-4,0,1")
    tilts = (0.0, 30.0, 60.0)
    several, attempts = np.zeros(3), np.zeros(3)

    def on_attempt(jobs, _pages, _values, out):
        for j, mode in zip(jobs, out.mode):
            attempts[j] += 1
            several[j] += MODES[int(mode)] == "several"

    results = run_protocols_c(default_csim, [("fixed", policy, "book", papers.PRINTER, t)
                                             for t in tilts], seed=0, batch=2,
                              on_attempt=on_attempt)
    assert attempts.tolist() == [r.attempts for r in results]
    share = several / attempts
    assert share[0] < share[1] < share[2], dict(zip(tilts, zip(several, attempts)))


@pytest.mark.xfail(strict=True, reason="known limitation (README, near-Coulomb friction): since "
                   "MuJoCo 4.2 the variant takes no second sheet on printer paper (coarse and "
                   "whole grid: 0 at 0 and at 60 deg; on 4.0.1: 2 and 4, whole grid 6 and 12)")
def test_coulomb_variant_takes_several_deep_and_more_at_60_deg():
    """The opt-in near-Coulomb friction (sim.physics_variant('coulomb')) takes a second sheet,
    only below the surface, and on more of printer paper's coarse closing actions at 60 deg than
    at 0 (measured on MuJoCo 4.0.1: 2 and 4 of 78, C MuJoCo 100 / 50)."""
    z_mm = coarse_closing_actions()[:, 1] * 1e3
    variant = cmujoco.CSimulator(physics_variant("coulomb"), solver_iterations=100,
                                 ls_iterations=50)
    several = {}
    for tilt in (0.0, 60.0):
        deep = coarse_outcomes(variant, scene.nominal_scene("book", papers.PRINTER, tilt)) >= 2
        assert deep.any() and (z_mm[deep] < 0).all(), (tilt, z_mm[deep])
        several[tilt] = int(deep.sum())
    assert several[60.0] > several[0.0], several


def test_open_gripper_takes_nothing(csim):
    p = scene.nominal_scene("book", papers.PRINTER, 0.0)
    models, states, obs, ends, _ = csim.swipe([p], np.random.default_rng(0))
    out = csim.attempt(models, [p], states, ends, np.array([[0.0, -0.001, 0.0, 0.0]]))
    assert out.sheets_moved[0] == 0


def test_ft_responds_to_the_paper(csim):
    """The paper's parameters reach the F/T reading at all (a weak check: see the next test)."""
    fts = {}
    for paper in ("printer", "coated", "plastic"):
        _, obs = sweep_z(csim, paper, 0.0, 0.0, [3])
        fts[paper] = obs["ft"][0]
    for a, b in (("printer", "coated"), ("printer", "plastic"), ("coated", "plastic")):
        assert np.abs(fts[a] - fts[b]).max() > 5e-3, (a, b, fts)


def ft_over_pages_and_tilts(sim):
    """{paper: (4, 6) F/T after the swipe at pages 0 / 40 and tilts 0 / 60 deg} (nominal papers,
    sensor noise as default)."""
    readings = {}
    for paper in ("printer", "coated", "plastic"):
        scenes = [scene.nominal_scene("book", papers.load_paper(paper), tilt, page=page)
                  for tilt in (0.0, 60.0) for page in (0, 40)]
        _, _, obs, _, div = sim.swipe(scenes, np.random.default_rng(0))
        assert not div.any()
        readings[paper] = np.asarray(obs["ft"])
    return readings


def raw_channels(ft):
    """(n, 3) fx, fz, my of (n, 6) readings."""
    return ft[:, [0, 2, 4]]


def friction_ratio(ft):
    """(n,) fx / fz of (n, 6) readings: the friction the finger feels per newton it presses."""
    return ft[:, 0] / ft[:, 2]


def ranges_disjoint(readings, features=raw_channels):
    """For each pair of papers in `readings` (ft_over_pages_and_tilts): is some feature's range
    disjoint from the other paper's?"""
    ranges = {}
    for paper, ft in readings.items():
        f = np.asarray(features(ft)).reshape(len(ft), -1)
        ranges[paper] = (f.min(axis=0), f.max(axis=0))
    out = {}
    for a, b in (("printer", "coated"), ("printer", "plastic"), ("coated", "plastic")):
        (lo_a, hi_a), (lo_b, hi_b) = ranges[a], ranges[b]
        out[a, b] = bool(((hi_a < lo_b) | (hi_b < lo_a)).any())
    return out


def test_ft_tells_the_papers_apart_over_pages_and_tilts(csim):
    """The issue's 'F/T differs systematically between paper types': over pages 0 / 40 and
    tilts 0 / 60 deg, the friction the finger feels, fx / fz, of one paper never enters
    another's range; the raw fx and my keep printer apart from coated paper too. The finger's
    friction follows the paper, and the F/T averages the last 30 readings, which hold the pad
    sliding on the sheet at the end of its rub (README, "The swipe's F/T tells the papers
    apart")."""
    readings = ft_over_pages_and_tilts(csim)
    disjoint = ranges_disjoint(readings, friction_ratio)
    assert all(disjoint.values()), disjoint
    raw = ranges_disjoint(readings)
    assert raw["printer", "coated"], raw


def test_ft_of_the_paper_blind_finger_tells_no_papers_apart():
    """The finger of the model until 2026-12-22 (sim.physics_variant('paper_blind_finger'):
    friction 1.2 on every paper, F/T the mean of the last 10 readings, once the pad has come
    to rest): neither fx / fz nor a raw channel separates any pair of papers."""
    readings = ft_over_pages_and_tilts(cmujoco.CSimulator(physics_variant("paper_blind_finger")))
    for features in (friction_ratio, raw_channels):
        disjoint = ranges_disjoint(readings, features)
        assert not any(disjoint.values()), disjoint


def test_ft_changes_with_the_page_index(csim):
    """The paper's Fig. 3: the F/T moves with the page. The fewer pages lie under the open
    one, the stiffer the stack and the harder the pad presses: plastic paper (0.151 mm a
    sheet, the tallest stack) at 0 deg reads |fz| 0.258 N at page 0 and 0.295 N at page 40
    (C MuJoCo 100 / 50)."""
    scenes = [scene.nominal_scene("book", papers.PLASTIC, 0.0, page=page) for page in (0, 40)]
    _, _, obs, _, div = csim.swipe(scenes, np.random.default_rng(0))
    assert not div.any()
    fz = np.abs(obs["ft"][:, 2])
    assert fz[1] > fz[0] + 0.02, fz


def test_ft_contact_variant_tells_the_papers_apart():
    """The opt-in variant (sim.physics_variant('ft_contact')): the friction the finger feels,
    fx / fz, separates all three papers over pages and tilts. Its raw channels separate
    printer from the other two (coated and plastic overlap)."""
    readings = ft_over_pages_and_tilts(cmujoco.CSimulator(physics_variant("ft_contact")))
    disjoint = ranges_disjoint(readings, friction_ratio)
    assert all(disjoint.values()), disjoint
    raw = ranges_disjoint(readings)
    assert raw["printer", "coated"] and raw["printer", "plastic"], raw


def test_all_scenarios_run_and_depth_sees_the_stack(csim):
    for scenario in ("book", "box", "single"):
        p = scene.nominal_scene(scenario, papers.PRINTER, 30.0)
        _, _, obs, _, div = csim.swipe([p], np.random.default_rng(1))
        assert not div.any()
        depth = obs["depth"][0]
        assert depth.shape == (60, 60) and np.isfinite(depth).all()
        centre = depth[26:34, 22:30]
        expected = csim.cfg.camera.height_m - csim.mapper.surface_height(p)
        assert abs(float(np.median(centre)) - float(expected)) < 1.5e-3


def test_depth_readings_in_the_camera_unit():
    """With a depth unit, C MuJoCo's swipe reports each noisy pixel on the unit's grid."""
    import dataclasses

    from flipbot_jax import depth as depth_lib

    unit = 0.001
    sim = cmujoco.CSimulator(dataclasses.replace(
        SimConfig(), camera=depth_lib.DepthCamera(depth_unit_m=unit)))
    p = scene.nominal_scene("book", papers.PRINTER, 0.0, depth_noise_std_m=0.0003)
    _, _, obs, _, div = sim.swipe([p], np.random.default_rng(0))
    assert not div.any()
    steps = obs["depth"][0] / unit
    np.testing.assert_allclose(steps, np.round(steps), rtol=0, atol=1e-3)   # float32 obs
    assert len(np.unique(obs["depth"][0])) > 1


def test_single_sheet_scene_takes_at_most_its_one_sheet(csim):
    acts = coarse_closing_actions()
    p = scene.nominal_scene("single", papers.PRINTER, 0.0)
    models, states, _, ends, div = csim.swipe([p], np.random.default_rng(0))
    n = len(acts)
    out = csim.attempt(models * n, [p] * n, np.repeat(states, n, 0), np.repeat(ends, n, 0), acts)
    assert not div.any() and not out.diverged.any()
    assert out.sheets_moved.max() == 1 and (out.sheets_moved == 1).sum() > 0
    assert (out.sheets_moved == 0).sum() > 0   # too shallow still moves nothing


@pytest.mark.parametrize("tilt", [30.0, 60.0])
def test_lone_sheet_on_a_tilted_table_is_taken_only_by_the_finger(csim, tilt):
    """A press above the sheet moves nothing on a tilted table: the sheet does not slide
    downhill on its own (it lies against a stop) and so is not counted as taken; a press in
    the band, 2 mm inside the free edge, still takes it (centred on the edge, half the finger
    rests on the table beyond and the take depends on theta)."""
    p = scene.nominal_scene("single", papers.PRINTER, tilt)
    models, states, _, ends, div = csim.swipe([p], np.random.default_rng(0))
    acts = np.array([[0.0, 6e-3, 0.0, 1.0], [-2e-3, -3e-3, 0.0, 1.0]])
    out = csim.attempt(models * 2, [p] * 2, np.repeat(states, 2, 0), np.repeat(ends, 2, 0), acts)
    assert not div.any() and not out.diverged.any()
    assert abs(float(csim.drag(models[0], states[0])[0])) < 3e-3   # settled where it was laid
    assert out.sheets_moved.tolist() == [0, 1], out.final_drag_m[:, 0]


@pytest.mark.parametrize("scenario, x_mm", [("single", 0.0), ("box", 6.0)])
def test_a_deep_press_does_not_bend_loose_sheets_over_the_stack_edge(csim, scenario, x_mm):
    """Under loose sheets the support reaches past their free edge: the finger pressing 6 mm
    below the surface at the edge presses them onto it. (When the block ended at the sheets'
    edge, this press bent a lone coated sheet's outer link 14 mm down over that edge, and a
    box's second sheet 16 mm.)"""
    p = scene.nominal_scene(scenario, papers.COATED, 0.0)
    models, states, _, ends, div = csim.swipe([p], np.random.default_rng(0))
    m = models[0]
    present = np.nonzero(csim.mapper.present_sheets(p))[0]
    links = [m.geom(f"sheet{k}_geom{csim.cfg.geometry.n_links - 1}").id for k in present]
    block = m.geom("block").id
    lowest = np.inf
    for d in csim.attempt_steps(m, states[0], ends[0], np.array([x_mm * 1e-3, -6e-3, 0.0, 1.0])):
        table_top = d.geom_xpos[block, 2] + m.geom_size[block, 2]
        for link in links:
            half_axis = d.geom_xmat[link].reshape(3, 3)[:, 2] * m.geom_size[link, 1]
            bottom = d.geom_xpos[link, 2] - abs(half_axis[2]) - m.geom_size[link, 0]
            lowest = min(lowest, bottom - table_top)
    assert not div.any()
    assert lowest > -1e-3, lowest   # the contacts' give (0.6 mm for three sheets), no edge


def test_unstable_c_simulation_counts_as_diverged():
    """C MuJoCo resets an unstable simulation's data (time jumps back): that is a divergence."""
    t = np.array([[[0.1], [0.2], [0.3]], [[0.1], [0.0], [0.001]]])
    assert cmujoco.CSimulator._was_reset(t).tolist() == [False, True]


@pytest.mark.parametrize("paper", ["printer", "coated"])   # coated: 77 of 78 on MuJoCo 4.0.1
def test_the_default_solver_setting_is_converged(csim, default_csim, paper):
    """At the model's own Newton / line-search iterations, C MuJoCo gives the outcomes of
    100 / 50 on every coarse closing action."""
    p = scene.nominal_scene("book", papers.load_paper(paper), 0.0)
    assert default_csim.mj_model.opt.iterations < csim.mj_model.opt.iterations
    np.testing.assert_array_equal(coarse_outcomes(default_csim, p), coarse_outcomes(csim, p))
