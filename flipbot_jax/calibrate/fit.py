"""Fit a paper's properties to swipe logs: each logged swipe replayed on C MuJoCo.

Each swipe is replayed relative to its own measured surface: the candidate stack settles, its
depth crop gives the simulated surface, and the logged wrist trajectory is shifted by the
difference, so the stack's height (and with it the thickness) is never fitted through the
surface. What is compared is each swipe's F/T over the hold's last `ft_average_steps` readings
(the phase mean the policy reads), fx and fz in the sensor's frame, whitened by the sensor's
noise on that mean: the robot's 100 Hz log and the simulator's 1 kHz one give the same mean.

The press depth is not known to better than the depth camera's error (0.25 mm steps, a bias
per set-up), and a fraction of a millimetre changes fz several-fold, so each swipe gets its
own press offset (bounded by +-2 mm). That offset takes up the fz level; what is left for the
paper is mostly the ratio of fx to fz, the friction the finger meets. Young's modulus,
thickness and grammage are fitted with it (left at the start paper's values they bias the
friction: plastic fitted from printer paper gave 0.435 for 0.334), but one press depth does
not determine them: fits of different logs of one paper scatter by factors while J^T J gives
them intervals of a few percent. So only the friction (IDENTIFIED) carries an interval; the
others keep their fitted values, which with it reproduce the logged F/T, and say they are not
determined. Even the friction's J^T J interval is too narrow (it covered the truth in 5 of 9
fits of bench/calibration_coverage.py): the pooled variance treats the unmodelled sheet-to-
sheet variation as independent noise. A second press depth at the same spot (the fz step between two known depths, free
of the offset) is the probe that would bear on stiffness; it is not recorded yet.

Friction: the model has one coefficient per contact; the fit scales the start paper's static
and kinetic friction together (their ratio kept), and the finger's friction follows the static
one by the model's rule (`Scene.pad_friction`): the fitted friction is this model's.
"""

from __future__ import annotations

import contextlib
import dataclasses
import io
import math
import time
from pathlib import Path

import numpy as np

from flipbot_jax.export.swipe_log import SwipeLogError, read_log

CHANNELS = (0, 2)                 # fx, fz of the sensor
CHANNEL_NAMES = ("fx", "fz")
PROPERTIES = ("friction_scale", "youngs_modulus_gpa", "thickness_mm", "density_gsm")
# finite-difference steps, relative for the paper's properties (contact-rich residuals: steps
# well above the solver's noise), absolute for the press offsets (m)
RELATIVE_STEP = dict(friction_scale=0.02, youngs_modulus_gpa=0.10, thickness_mm=0.05,
                     density_gsm=0.05)
DEFAULT_PROPERTIES = PROPERTIES
DEFAULT_STARTS = ("printer", "coated", "plastic")   # Table II's papers
PRESS_OFFSET_BOUND_M = 0.002
PRESS_OFFSET_STEP_M = 5e-5
MIN_SWIPES = 5                    # swipes in contact needed for a fit
CONTACT_SIGMAS = 10.0             # |fz| below this many noise sigmas: no contact, left out
# what one press depth determines (bench/calibration_coverage.py, 3 papers x 3 seeds): the
# static friction, within 6.7% on 6 of 9 fits (a grippy paper's 9-21% low on the other
# three); Young's modulus, thickness and grammage scattered by factors between sets of logs of
# one paper, their J^T J intervals notwithstanding
IDENTIFIED = ("friction_scale",)
DETERMINED_WITHIN = 0.25          # and then only if its 95% half-width is below this fraction
                                  # of its value


@dataclasses.dataclass(frozen=True)
class Swipes:
    """The logged swipes a fit uses (n of them), as arrays."""
    paper: str
    scenario: tuple
    tilt_deg: np.ndarray
    page: np.ndarray
    surface_m: np.ndarray
    touch: np.ndarray        # (n, T, 3) commanded wrist targets of the touch
    ft: np.ndarray           # (n, 2) phase means of fx, fz
    sigma: np.ndarray        # (2,) the sensor's noise on those means
    left_out: tuple          # (log, swipe index, why) of each swipe not used


def _phase_mean(swipe, window_s: float) -> np.ndarray:
    t, values = swipe["ft"]["t_s"], swipe["ft"]["values"]
    keep = t >= t[-1] - window_s + 1e-9
    return values[keep][:, list(CHANNELS)].mean(axis=0), int(keep.sum())


def _touch(swipe, where: str, sim_cfg) -> np.ndarray:
    """The touch's (T, 3) wrist targets: logged, or rebuilt from the swipe's parameters when
    they are the simulator's own."""
    from flipbot_jax.physics import motion

    mo = sim_cfg.motion
    c = swipe["commanded"]
    if "z_m" in c:
        z = np.asarray(c["z_m"], float)
        if len(z) != mo.swipe_steps:
            raise SwipeLogError(f"{where}: its commanded trajectory has {len(z)} targets; the "
                                f"fit replays the simulator's {mo.swipe_steps}-step touch")
        return np.stack([np.asarray(c["x_m"], float), z, np.zeros_like(z)], axis=-1)
    mine = dict(tolerance_m=mo.tolerance_m, press_m=mo.swipe_press_m, rub_m=mo.rub_m)
    other = {k: v for k, v in c.items() if k in mine and not math.isclose(v, mine[k])}
    if other or set(c) - set(mine):
        raise SwipeLogError(f"{where}: swipe parameters {c} are not the simulator's {mine}: "
                            "log the commanded trajectory instead")
    touch, _ = motion.swipe_controls(swipe["surface_m"], sim_cfg.geometry.pad_radius_m,
                                     np.zeros(2), mo)
    return np.asarray(touch, float)


def load_swipes(paths, sim_cfg, ft_noise_std: float) -> Swipes:
    """Every swipe of the logs, checked; SwipeLogError names what cannot be fitted: a log of
    another paper than the first (a fit is one paper), fewer than MIN_SWIPES swipes in
    contact, a trajectory the simulator's touch cannot replay."""
    mo = sim_cfg.motion
    window_s = mo.ft_average_steps * sim_cfg.solver.timestep_s
    rows, left_out, paper = [], [], None
    for path in paths:
        header, swipes = read_log(path)
        name = header.get("paper", "")
        if paper is None:
            paper = name
        elif name != paper:
            raise SwipeLogError(f"{path} is a log of paper {name!r}, {paths[0]} of {paper!r}: a "
                                "fit combines the logs of one paper only")
        for s in swipes:
            where = f"{path} swipe {s['swipe']}"
            ft, readings = _phase_mean(s, window_s)
            sigma = ft_noise_std / math.sqrt(readings)
            if abs(ft[1]) < CONTACT_SIGMAS * sigma:
                left_out.append((str(path), s["swipe"], "no contact (fz within the noise)"))
                continue
            rows.append((s, _touch(s, where, sim_cfg), ft, sigma))
    if len(rows) < MIN_SWIPES:
        raise SwipeLogError(f"{len(rows)} swipes in contact in {', '.join(map(str, paths))}; a "
                            f"fit needs at least {MIN_SWIPES}")
    sigma = max(r[3] for r in rows)
    return Swipes(paper=paper or "fitted", scenario=tuple(r[0]["scenario"] for r in rows),
                  tilt_deg=np.array([r[0]["tilt_deg"] for r in rows]),
                  page=np.array([r[0]["page"] for r in rows]),
                  surface_m=np.array([r[0]["surface_m"] for r in rows]),
                  touch=np.stack([r[1] for r in rows]), ft=np.stack([r[2] for r in rows]),
                  sigma=np.full(2, sigma), left_out=tuple(left_out))


class Replay:
    """The logged swipes replayed on a candidate paper: F/T phase means (n, 2) for each of k
    candidates at once (one compiled program, k x n lanes)."""

    def __init__(self, swipes: Swipes, sim_cfg):
        import jax
        import jax.numpy as jnp

        from flipbot_jax.physics import camera, motion
        from flipbot_jax.physics.backend import make_physics

        self.swipes, self.jnp = swipes, jnp
        physics = make_physics(sim_cfg)
        mo = physics.cfg.motion
        settle = jnp.asarray(motion.settle_controls(mo, np, np.float64))
        window = mo.ft_window()

        def one(p, touch, logged_surface, offset):
            m = physics.scene_model(p)
            rest = physics.rollout(m, physics.initial_data(m, p), settle,
                                   ft_window=mo.tare_window(), drag_steps=())
            surface = camera.surface_estimate(physics.depth_image(m, rest.data), physics.cfg.camera,
                                              jnp)
            touch = touch.at[:, 1].add((surface - logged_surface + offset).astype(touch.dtype))
            hold = physics.rollout(m, rest.data, touch, ft_window=window, drag_steps=())
            return (hold.ft - rest.ft)[jnp.asarray(CHANNELS)]

        self._program = jax.jit(jax.vmap(one))
        self.calls = 0

    def __call__(self, papers, offsets) -> np.ndarray:
        """(k, n, 2) phase means for k candidate papers and (k, n) press offsets."""
        from flipbot_jax.physics.scene import nominal_scene, stack_scenes

        sw, jnp = self.swipes, self.jnp
        scenes = [nominal_scene(sw.scenario[i], paper, float(sw.tilt_deg[i]), int(sw.page[i]))
                  for paper in papers for i in range(len(sw.page))]
        k = len(papers)
        ft = self._program(stack_scenes(scenes), jnp.asarray(np.tile(sw.touch, (k, 1, 1))),
                           jnp.asarray(np.tile(sw.surface_m, k)),
                           jnp.asarray(np.asarray(offsets, float).reshape(-1)))
        self.calls += 1
        return np.asarray(ft, float).reshape(k, len(sw.page), 2)


def candidate_paper(start, values: dict):
    """The paper of property values (PROPERTIES' names) around paper `start`: the friction
    scales start's static and kinetic friction together."""
    s = float(values["friction_scale"])
    return dataclasses.replace(
        start, static_friction=s * start.static_friction,
        kinetic_friction=s * start.kinetic_friction,
        youngs_modulus_gpa=float(values["youngs_modulus_gpa"]),
        thickness_mm=float(values["thickness_mm"]), density_gsm=float(values["density_gsm"]))


def _bounds(start) -> dict:
    from flipbot_jax.papers import _BOUNDS

    friction_hi = min(_BOUNDS["static_friction"][1] / start.static_friction,
                      _BOUNDS["kinetic_friction"][1] / start.kinetic_friction)
    return dict(friction_scale=(0.2, friction_hi), youngs_modulus_gpa=_BOUNDS["youngs_modulus_gpa"],
                thickness_mm=(0.02, 0.6), density_gsm=(20.0, _BOUNDS["density_gsm"][1]))


def _fit_from(start, fitted_names, replay: Replay, swipes: Swipes, max_iters: int, say) -> dict:
    """One Gauss-Newton fit (sysid.optimize, scipy's trust region) from paper `start`: the
    fitted properties' values, their 95% half-widths, the press offsets, the residual."""
    from mujoco import sysid

    t0 = time.time()
    n, n_props = len(swipes.page), len(fitted_names)
    bounds = _bounds(start)
    initial = dict(friction_scale=1.0, youngs_modulus_gpa=start.youngs_modulus_gpa,
                   thickness_mm=start.thickness_mm, density_gsm=start.density_gsm)
    params = sysid.ParameterDict()
    for name in fitted_names:
        params.add(sysid.Parameter(name, initial[name], *bounds[name]))
    for i in range(n):
        params.add(sysid.Parameter(f"press_offset_{i}", 0.0, -PRESS_OFFSET_BOUND_M,
                                   PRESS_OFFSET_BOUND_M))

    def paper(x):   # the properties not fitted stay at the start paper's values
        return candidate_paper(start, initial | dict(zip(fitted_names, x[:n_props])))

    def whitened(ft):
        return ((ft - swipes.ft) / swipes.sigma).reshape(*ft.shape[:-2], -1)

    def residual(x, _params=None):
        r = whitened(replay([paper(x)], [x[n_props:]])[0])
        say(f"calibrate fit from {start.name}: replay {replay.calls}, rms "
            f"{np.sqrt(np.mean(r ** 2)):.2f} sigma, {time.time() - t0:.0f} s")
        return [r], None, None

    def jacobian(x):
        """Forward differences in one batch: one candidate per property, one for every press
        offset at once (swipe i's F/T depends on its own offset only)."""
        offsets = x[n_props:]
        cands, offs, steps = [paper(x)], [offsets], []
        for j, name in enumerate(fitted_names):
            h = RELATIVE_STEP[name] * x[j]
            h = -h if x[j] + h > bounds[name][1] else h
            c = x.copy()
            c[j] += h
            cands.append(paper(c))
            offs.append(offsets)
            steps.append(h)
        h_z = np.where(offsets + PRESS_OFFSET_STEP_M > PRESS_OFFSET_BOUND_M,
                       -PRESS_OFFSET_STEP_M, PRESS_OFFSET_STEP_M)
        cands.append(paper(x))
        offs.append(offsets + h_z)
        r = whitened(replay(cands, offs))   # (k, 2n)
        jac = np.zeros((2 * n, len(x)))
        for j, h in enumerate(steps):
            jac[:, j] = (r[1 + j] - r[0]) / h
        dz = (r[-1] - r[0]).reshape(n, 2) / h_z[:, None]
        for i in range(n):
            jac[2 * i:2 * i + 2, n_props + i] = dz[i]
        return jac

    initial_rms = float(np.sqrt(np.mean(residual(params.as_vector())[0][0] ** 2)))
    with contextlib.redirect_stdout(io.StringIO()):   # the optimiser's own iteration table
        found, _ = sysid.optimize(params, residual, optimizer="scipy", verbose=False,
                                  jac=jacobian, x_scale="jac", max_iters=max_iters)
    x = found.as_vector()
    r_star = residual(x)[0]
    _, half_width = sysid.calculate_intervals(r_star, jacobian(x))
    values = initial | dict(zip(fitted_names, x[:n_props]))
    widths = {k: float("nan") for k in PROPERTIES} | dict(zip(fitted_names,
                                                               half_width[:n_props]))
    return dict(start=start, values=values, widths=widths, bounds=bounds, offsets=x[n_props:],
                rms=float(np.sqrt(np.mean(r_star[0] ** 2))), initial_rms=initial_rms,
                fitted=replay([paper(x)], [x[n_props:]])[0], seconds=time.time() - t0)


def fit(paths, starts=DEFAULT_STARTS, properties=DEFAULT_PROPERTIES, sim_cfg=None,
        ft_noise_std: float | None = None, max_iters: int = 30, progress=None) -> dict:
    """Fit the paper of the swipe logs `paths`: one fit from each paper of `starts`, the one
    with the smallest residual kept (the residual has local minima: from one start the fit
    can stop far from the paper). Returns the fitted paper's dict (the paper JSON, with its
    `calibration` block) under 'paper' and the fit's record (residuals, intervals, swipes left
    out, each start's residual, time) under 'report'."""
    from flipbot_jax.env.nuisance import Nuisance
    from flipbot_jax.papers import load_paper
    from flipbot_jax.physics.config import SimConfig

    t0 = time.time()
    sim_cfg = sim_cfg or SimConfig(backend="c")
    if sim_cfg.backend != "c":
        raise ValueError("calibrate fit replays swipes on C MuJoCo (sim.backend 'c')")
    noise = Nuisance().ft_noise_std if ft_noise_std is None else ft_noise_std
    if not noise > 0:
        raise ValueError(f"ft_noise_std must be positive, got {noise!r}")
    unknown = sorted(set(properties) - set(PROPERTIES))
    if unknown or not properties:
        raise ValueError(f"calibrate fit: properties must be among {PROPERTIES}, got "
                         f"{list(properties)!r}")
    if isinstance(max_iters, bool) or not isinstance(max_iters, int) or max_iters < 1:
        raise ValueError(f"calibrate fit: max_iters must be an integer >= 1, got {max_iters!r}")
    paths = [Path(p) for p in paths]
    if not paths:
        raise ValueError("calibrate fit needs at least one log")
    start_papers = [load_paper(s) for s in starts]
    if not start_papers:
        raise ValueError("calibrate fit needs at least one start paper")
    swipes = load_swipes(paths, sim_cfg, noise)
    n = len(swipes.page)
    fitted_names = [k for k in PROPERTIES if k in properties]
    say = progress or (lambda msg: None)
    say(f"calibrate fit: {n} swipes in contact ({len(swipes.left_out)} left out), fitting "
        f"{', '.join(fitted_names)} from {', '.join(p.name for p in start_papers)}")
    replay = Replay(swipes, sim_cfg)
    tries = [_fit_from(p, fitted_names, replay, swipes, max_iters, say) for p in start_papers]
    best = min(tries, key=lambda t: t["rms"])
    start_paper, values, widths, bounds = best["start"], best["values"], best["widths"], \
        best["bounds"]
    determined = {k: bool(k in IDENTIFIED and k in fitted_names and np.isfinite(widths[k])
                          and widths[k] < DETERMINED_WITHIN * values[k]
                          and bounds[k][0] < values[k] < bounds[k][1]) for k in PROPERTIES}
    paper, calibration = _paper_with_calibration(start_paper, swipes, values, widths, determined,
                                                 fitted_names, paths)
    report = dict(swipes=n, left_out=[list(s) for s in swipes.left_out], start=start_paper.name,
                  residual_rms_sigma=best["rms"], sigma_n=float(swipes.sigma[0]),
                  starts={t["start"].name: dict(residual_rms_sigma=t["rms"],
                                                initial_rms_sigma=t["initial_rms"],
                                                seconds=t["seconds"]) for t in tries},
                  values={k: float(v) for k, v in values.items()},
                  half_width_95={k: float(v) for k, v in widths.items()},
                  determined=determined,
                  press_offsets_m=[float(v) for v in best["offsets"]],
                  measured=swipes.ft.tolist(), fitted=best["fitted"].tolist(),
                  fitted_properties=fitted_names, replays=replay.calls,
                  seconds=time.time() - t0)
    say(f"calibrate fit: done in {report['seconds']:.0f} s, best from {start_paper.name}, rms "
        f"{best['rms']:.2f} sigma")
    return dict(paper=paper, calibration=calibration, report=report)


def _paper_with_calibration(start, swipes, values, widths, determined, fitted, paths):
    """The fitted paper's JSON dict: Table II's fields, then the `calibration` block. A
    property the swipe determines carries its interval; one fitted but not determined keeps
    its fitted value (with the others it reproduces the logged F/T) and no interval; one not
    fitted keeps the start paper's value."""
    from flipbot_jax.papers import CALIBRATION_FORMAT

    scale = dict(static_friction=start.static_friction, kinetic_friction=start.kinetic_friction)
    props = {}
    for name in ("static_friction", "kinetic_friction", *PROPERTIES[1:]):
        key = "friction_scale" if name in scale else name
        value, half = values[key] * scale.get(name, 1.0), widths[key] * scale.get(name, 1.0)
        if determined[key]:
            entry = dict(value=value, interval_95=[value - half, value + half], source="fit")
        elif key in fitted:
            entry = dict(value=value, interval_95=None, source=(
                f"fit, jointly with the friction; not determined by one press depth (J^T J gave "
                f"+- {half:.3g}, but fits of other logs of one paper scatter far wider)"))
        else:
            entry = dict(value=value, interval_95=None, source=f"start paper '{start.name}'")
        props[name] = {k: (float(v) if isinstance(v, (float, np.floating)) else
                           [float(x) for x in v] if isinstance(v, list) else v)
                       for k, v in entry.items()}
    if "kinetic_friction" in props and determined["friction_scale"]:
        props["kinetic_friction"]["source"] = (
            "fit, scaled with the static friction (the start paper's kinetic / static ratio)")
    paper = dict(name=swipes.paper or "fitted", **{k: v["value"] for k, v in props.items()})
    calibration = dict(format=CALIBRATION_FORMAT, method="calibrate fit: swipes replayed on C "
                       "MuJoCo, fx / fz phase means", logs=[str(p) for p in paths],
                       swipes=len(swipes.page), start=start.name, properties=props)
    return paper, calibration
