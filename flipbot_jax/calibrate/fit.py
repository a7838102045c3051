"""Fit a paper's properties to swipe logs: each logged swipe replayed on C MuJoCo.

Each swipe is replayed relative to its own measured surface: the candidate stack settles, its
depth crop gives the simulated surface, and the logged wrist trajectory is shifted by the
difference, so the stack's height is never fitted through the replayed surface. The
thickness is measured instead, where the logs span pages of a book or a box: the logged
surface drops one sheet a page (`thickness_from_surfaces`), and the fit holds it there.
What is compared is each swipe's F/T over the hold's last `ft_average_steps` readings
(the phase mean the policy reads), fx and fz in the sensor's frame, whitened by the sensor's
noise on that mean: the robot's 100 Hz log and the simulator's 1 kHz one give the same mean.

The press depth is not known to better than the depth camera's error (0.25 mm steps, a bias
per set-up), and a fraction of a millimetre changes fz several-fold, so each spot gets its own
press offset (bounded by +-2 mm): a swipe, or a swipe and its second, deeper press planned from
the same look (the log's `spot`), whose fz step between two known depths is free of the
offset. That offset takes up the fz level; what is left for the paper is mostly the ratio of
fx to fz, the friction the finger meets. Young's modulus and grammage are not determined by
the swipe: fitted with the friction, fits of different logs of one paper scatter by factors
while J^T J gives them a few percent, with one press depth or two (bench/
calibration_coverage.py), and a fitted modulus can make sheets so stiff that a policy trained
on them fails on the real paper. So by default (DEFAULT_PROPERTIES) they keep a stated
default, the values of the start paper whose fit matched the logs best, and only the friction
(and the thickness where the logs do not measure it) is fitted; `properties` can fit them too.

The static friction's interval comes from the residual's profile (`friction_profile`), not
from J^T J: on a grippy paper the finger stops sliding, fx / fz stops growing with the
friction, and the profile stays flat up to the fit's bound, which a derivative at one point
does not show. The interval then says "at least", and the friction is marked not determined.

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
# fitted by default: what the swipe determines (the thickness is measured from the surfaces
# where the logs span pages); Young's modulus and grammage keep the best start's values
DEFAULT_PROPERTIES = ("friction_scale", "thickness_mm")
DEFAULT_STARTS = ("printer", "coated", "plastic")   # Table II's papers
PRESS_OFFSET_BOUND_M = 0.002
PRESS_OFFSET_STEP_M = 5e-5
MIN_SWIPES = 5                    # swipes in contact needed for a fit
MIN_PAGE_SPAN = 10                # pages between a stack's swipes for the thickness from depth
CONTACT_SIGMAS = 10.0             # |fz| below this many noise sigmas: no contact, left out
DETERMINED_WITHIN = 0.25          # the friction is determined where its profile interval is
                                  # closed and its half-width below this fraction of its value
# the friction's interval: the residual profiled over these multiples of the fitted friction,
# the other properties and the press offsets refitted (Levenberg-Marquardt steps) at each one
PROFILE_SCALES = (0.6, 0.7, 0.8, 0.9, 0.95, 1.05, 1.1, 1.25, 1.5)
PROFILE_ITERS = 4
# not determined by the swipe (bench/calibration_coverage.py): held at the best start's values
# by default, refitted in the friction's profile
UNDETERMINED = ("youngs_modulus_gpa", "density_gsm")
PROFILE_REFINE_ROUNDS = 3         # bisections of each closed end of the friction's interval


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
    spot: np.ndarray         # (n,) each swipe's spot, 0 .. spots - 1: one press offset each
    stack: np.ndarray        # (n,) each swipe's stack (a log's scenario): one set-up, one height

    @property
    def spots(self) -> int:
        return int(self.spot.max()) + 1


def _phase_mean(swipe, window_s: float) -> np.ndarray:
    t, values = swipe["ft"]["t_s"], swipe["ft"]["values"]
    keep = t >= t[-1] - window_s + 1e-9
    return values[keep][:, list(CHANNELS)].mean(axis=0), int(keep.sum())


def _touch(swipe, where: str, sim_cfg) -> np.ndarray:
    """The touch's (T, 3) wrist targets: logged, or rebuilt from the swipe's parameters when
    they are the simulator's own (the press depth may be deeper: a second press)."""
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
    other = {k: v for k, v in c.items() if k in mine and k != "press_m"
             and not math.isclose(v, mine[k])}
    press = c.get("press_m", math.nan)
    if other or set(c) != set(mine) or not (
            mo.swipe_press_m <= press <= mo.swipe_press_m + motion.MAX_EXTRA_PRESS_M + 1e-12):
        raise SwipeLogError(f"{where}: swipe parameters {c} are not the simulator's {mine} "
                            f"(press_m may be up to {motion.MAX_EXTRA_PRESS_M} m deeper): log "
                            "the commanded trajectory instead")
    touch, _ = motion.swipe_controls(swipe["surface_m"], sim_cfg.geometry.pad_radius_m,
                                     np.zeros(2), dataclasses.replace(mo, swipe_press_m=press))
    return np.asarray(touch, float)


def load_swipes(paths, sim_cfg, ft_noise_std: float) -> Swipes:
    """Every swipe of the logs, checked; SwipeLogError names what cannot be fitted: a log of
    another paper than the first (a fit is one paper), fewer than MIN_SWIPES swipes in
    contact, a trajectory the simulator's touch cannot replay. Swipes of one log that share a
    `spot` (a swipe and its second press) share one press offset."""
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
            spot = (str(path), s["spot"]) if s.get("spot") is not None else (str(path), where)
            rows.append((s, _touch(s, where, sim_cfg), ft, sigma, spot))
    if len(rows) < MIN_SWIPES:
        raise SwipeLogError(f"{len(rows)} swipes in contact in {', '.join(map(str, paths))}; a "
                            f"fit needs at least {MIN_SWIPES}")
    sigma = max(r[3] for r in rows)
    spot_ids, stack_ids = {}, {}
    spot = np.array([spot_ids.setdefault(r[4], len(spot_ids)) for r in rows])
    stack = np.array([stack_ids.setdefault((r[4][0], r[0]["scenario"]), len(stack_ids))
                      for r in rows])
    return Swipes(spot=spot, stack=stack, paper=paper or "fitted", scenario=tuple(r[0]["scenario"] for r in rows),
                  tilt_deg=np.array([r[0]["tilt_deg"] for r in rows]),
                  page=np.array([r[0]["page"] for r in rows]),
                  surface_m=np.array([r[0]["surface_m"] for r in rows]),
                  touch=np.stack([r[1] for r in rows]), ft=np.stack([r[2] for r in rows]),
                  sigma=np.full(2, sigma), left_out=tuple(left_out))


def thickness_from_surfaces(swipes: Swipes) -> dict | None:
    """The paper's thickness from the logged surfaces: on a book or a box the stack's top
    drops one sheet a page, so the depth camera's surface against the page index has slope
    -thickness (least squares, one intercept per stack: each set-up has its own depth bias;
    95% interval from Student's t). None where the logs cannot tell (single sheets, fewer
    than MIN_PAGE_SPAN pages apart, too few swipes, a slope that is not a thickness)."""
    from scipy import stats

    use = np.array([sc != "single" for sc in swipes.scenario])
    if use.sum() < 4:
        return None
    page, surface = swipes.page[use].astype(float), swipes.surface_m[use]
    stacks = np.unique(swipes.stack[use], return_inverse=True)[1]
    span = max(np.ptp(page[stacks == k]) for k in range(stacks.max() + 1))
    dof = len(page) - 1 - (stacks.max() + 1)
    if span < MIN_PAGE_SPAN or dof < 2:
        return None
    a = np.concatenate([page[:, None], np.eye(stacks.max() + 1)[stacks]], axis=1)
    coef, *_ = np.linalg.lstsq(a, surface, rcond=None)
    r = surface - a @ coef
    se = math.sqrt(r @ r / dof * np.linalg.pinv(a.T @ a)[0, 0])
    value, half = -coef[0] * 1e3, stats.t.ppf(0.975, dof) * se * 1e3
    if not value > half:
        return None
    return dict(value_mm=float(value), interval_mm=(float(value - half), float(value + half)),
                swipes=int(use.sum()), pages=(int(page.min()), int(page.max())), dof=int(dof),
                surface_rms_m=float(math.sqrt(r @ r / dof)))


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


def _offset_steps(offsets):
    """Each press offset's finite-difference step, backwards at the upper bound."""
    return np.where(offsets + PRESS_OFFSET_STEP_M > PRESS_OFFSET_BOUND_M, -PRESS_OFFSET_STEP_M,
                    PRESS_OFFSET_STEP_M)


def _jacobian(r0, moved, steps, r_offsets, h_z, spot, spots: int) -> np.ndarray:
    """(2n, p + spots) forward differences of the whitened residual r0 (2n,): a column per
    property from `moved` (p, 2n), each moved by its `steps` (p,), then one per spot from
    `r_offsets` (2n,), every offset moved by `h_z` (spots,) at once: swipe i's F/T depends on
    its own spot's offset only."""
    n, p = len(spot), len(steps)
    jac = np.zeros((2 * n, p + spots))
    jac[:, :p] = ((moved - r0) / np.reshape(steps, (-1, 1))).T
    dz = (r_offsets - r0).reshape(n, 2) / h_z[spot][:, None]
    jac[np.arange(2 * n), p + np.repeat(spot, 2)] = dz.reshape(-1)
    return jac


def _fit_from(start, fitted_names, replay: Replay, swipes: Swipes, max_iters: int, say) -> dict:
    """One Gauss-Newton fit (sysid.optimize, scipy's trust region) from paper `start`: the
    fitted properties' values, their 95% half-widths, the press offsets (one a spot), the
    residual."""
    from mujoco import sysid

    t0 = time.time()
    n_props, spot = len(fitted_names), swipes.spot
    bounds = _bounds(start)
    initial = dict(friction_scale=1.0, youngs_modulus_gpa=start.youngs_modulus_gpa,
                   thickness_mm=start.thickness_mm, density_gsm=start.density_gsm)
    params = sysid.ParameterDict()
    for name in fitted_names:
        params.add(sysid.Parameter(name, initial[name], *bounds[name]))
    for i in range(swipes.spots):
        params.add(sysid.Parameter(f"press_offset_{i}", 0.0, -PRESS_OFFSET_BOUND_M,
                                   PRESS_OFFSET_BOUND_M))

    def paper(x):   # the properties not fitted stay at the start paper's values
        return candidate_paper(start, initial | dict(zip(fitted_names, x[:n_props])))

    def whitened(ft):
        return ((ft - swipes.ft) / swipes.sigma).reshape(*ft.shape[:-2], -1)

    def residual(x, _params=None):
        r = whitened(replay([paper(x)], [x[n_props:][spot]])[0])
        say(f"calibrate fit from {start.name}: replay {replay.calls}, rms "
            f"{np.sqrt(np.mean(r ** 2)):.2f} sigma, {time.time() - t0:.0f} s")
        return [r], None, None

    def jacobian(x):
        """Forward differences in one batch: one candidate per property, one for every press
        offset at once."""
        offsets = x[n_props:]
        cands, steps = [paper(x)], []
        for j, name in enumerate(fitted_names):
            h = RELATIVE_STEP[name] * x[j]
            h = -h if x[j] + h > bounds[name][1] else h
            c = x.copy()
            c[j] += h
            cands.append(paper(c))
            steps.append(h)
        h_z = _offset_steps(offsets)
        cands.append(paper(x))
        offs = [offsets[spot]] * (1 + n_props) + [(offsets + h_z)[spot]]
        r = whitened(replay(cands, offs))   # (k, 2n)
        return _jacobian(r[0], r[1:-1], np.asarray(steps), r[-1], h_z, spot, swipes.spots)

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
                fitted=replay([paper(x)], [x[n_props:][spot]])[0], seconds=time.time() - t0)


def friction_profile(best, fitted_names, replay: Replay, swipes: Swipes, say) -> dict:
    """The friction's 95% interval from the residual's profile: the sum of squares at the
    fitted friction and PROFILE_SCALES x it, the other properties and each spot's press offset
    refitted there (PROFILE_ITERS Levenberg-Marquardt steps from the fit's values): the fitted
    ones and the UNDETERMINED ones the fit holds at a default, so that the interval does not
    rest on that default. Against an F(1, dof) threshold on the pooled variance at the
    profile's lowest point (dof: the residuals less the friction, the refitted properties and
    the offsets). Each closed end is then bisected PROFILE_REFINE_ROUNDS times between the
    grid points that bracket it (the profile is convex there, so a straight line between
    coarse points would put the end too far in). Where the contact's fx / fz stops growing
    with the friction the profile stays flat and the interval runs to the fit's bound; J^T J,
    a derivative at one point, does not see that. Where a scanned friction beats the
    optimiser's end by more than the threshold, the value moves to the profile's minimum
    (`_profile_minimum`). Where the fit holds UNDETERMINED properties at a default, the value
    is instead the minimum of a second profile on the same grid with them held (the friction
    that goes with the defaults the paper keeps), and the interval is widened to hold it."""
    from scipy import stats

    start, values, bounds = best["start"], best["values"], best["bounds"]
    lo_bound, hi_bound = bounds["friction_scale"]
    s0 = values["friction_scale"]
    scales = np.unique(np.clip(s0 * np.asarray((1.0, *PROFILE_SCALES)), lo_bound, hi_bound))
    # refitted at each friction: the other fitted properties and those the swipe does not
    # determine, held by the fit at their defaults, so that the interval holds whatever they are
    others = [name for name in PROPERTIES if name != "friction_scale" and (
        name in fitted_names or name in UNDETERMINED)]
    held = [name for name in fitted_names if name != "friction_scale"]   # the fit's own model
    n, spot, k = len(swipes.page), swipes.spot, swipes.spots

    def profiled(scales, others=others):
        """The sum of squares at each friction scale of `scales`, `others` and the offsets
        refitted."""
        g, p = len(scales), len(others)
        low_q = np.array([bounds[name][0] for name in others])
        high_q = np.array([bounds[name][1] for name in others])

        def residuals(q, z):   # (g, 2n) whitened, at grid point i's properties q[i], offsets z[i]
            papers = [candidate_paper(start, values | dict(friction_scale=float(sc))
                                      | dict(zip(others, qi))) for sc, qi in zip(scales, q)]
            return ((replay(papers, z[:, spot]) - swipes.ft) / swipes.sigma).reshape(g, -1)

        q = np.tile([values[name] for name in others], (g, 1)).reshape(g, p)
        z = np.tile(best["offsets"], (g, 1))
        r = residuals(q, z)
        ss, damping = (r ** 2).sum(1), np.full(g, 1e-2)
        for _ in range(PROFILE_ITERS):
            hq = q * np.array([RELATIVE_STEP[name] for name in others])
            hq = np.where(q + hq > high_q, -hq, hq)
            hz = _offset_steps(z)
            moved = np.array([residuals(q + hq * (np.arange(p) == j), z) for j in range(p)]
                             ).reshape(p, g, r.shape[1])
            moved_z = residuals(q, z + hz)
            new_q, new_z = q.copy(), z.copy()
            for i in range(g):
                jac = _jacobian(r[i], moved[:, i], hq[i], moved_z[i], hz[i], spot, k)
                normal = jac.T @ jac
                step = -np.linalg.solve(normal + damping[i] * np.diag(np.diag(normal))
                                        + 1e-12 * np.eye(p + k), jac.T @ r[i])
                new_q[i] = np.clip(q[i] + step[:p], low_q, high_q)
                new_z[i] = np.clip(z[i] + step[p:], -PRESS_OFFSET_BOUND_M, PRESS_OFFSET_BOUND_M)
            new_r = residuals(new_q, new_z)
            new_ss = (new_r ** 2).sum(1)
            better = new_ss < ss
            q[better], z[better], r[better], ss[better] = (new_q[better], new_z[better],
                                                           new_r[better], new_ss[better])
            damping = np.where(better, damping / 3, damping * 10)
        return ss

    dof = max(2 * n - k - 1 - len(others), 1)
    f95 = float(stats.f.ppf(0.95, 1, dof))
    conditional = None
    if held != others:   # the value: the fit's own model, the defaults held, on the same grid
        conditional = profiled(scales, held)
        say("calibrate fit: friction profile at the held defaults done")
    points = dict(zip(scales.tolist(), profiled(scales).tolist()))
    say("calibrate fit: friction profile, grid done")
    for round_ in range(PROFILE_REFINE_ROUNDS + 1):
        xs = np.array(sorted(points))
        ss = np.array([points[x] for x in xs])
        threshold = f95 * ss.min() / dof
        value, low, high, open_low, open_high = profile_interval(xs, ss, s0, threshold,
                                                                 (lo_bound, hi_bound))
        if round_ == PROFILE_REFINE_ROUNDS:
            break
        ends = [end for end, is_open in ((low, open_low), (high, open_high)) if not is_open]
        mids = [0.5 * (xs[xs < end].max(initial=lo_bound) + xs[xs > end].min(initial=hi_bound))
                for end in ends]
        mids = [m for m in mids if not np.isclose(xs, m).any()]
        if not mids:
            break
        mids = np.array(mids + mids[:1])[:2]   # two points a round: one compiled batch size
        points.update(zip(mids.tolist(), profiled(mids).tolist()))
        say(f"calibrate fit: friction profile, ends refined ({round_ + 1} of "
            f"{PROFILE_REFINE_ROUNDS})")
    if conditional is not None:   # the friction that goes with the held defaults, inside
        value = _profile_minimum(scales, conditional)
        low, high = min(low, value), max(high, value)
    return dict(value=value, interval=(low, high), open_low=open_low, open_high=open_high,
                scales=xs.tolist(), sum_sq=ss.tolist(), threshold=threshold, dof=dof,
                held_scales=scales.tolist(),
                held_sum_sq=None if conditional is None else conditional.tolist())


def profile_interval(xs, ss, s0: float, threshold: float, bounds):
    """(value, low, high, open low, open high) of a profile: sums of squares `ss` at the sorted
    points `xs`, `s0` the optimiser's end among them. The interval spans the points within
    `threshold` of the lowest, out to where the profile crosses it (linear between points); a
    side still within it at the scan's last point is open and runs to `bounds`. The value is
    s0 if inside, else the profile's minimum."""
    xs, ss = np.asarray(xs, float), np.asarray(ss, float)
    excess = ss - ss.min() - threshold
    inside = excess <= 0
    i_lo, i_hi = int(np.argmax(inside)), len(xs) - 1 - int(np.argmax(inside[::-1]))

    def crossing(i, j):
        return float(xs[i] + (xs[j] - xs[i]) * excess[i] / (excess[i] - excess[j]))

    open_low, open_high = i_lo == 0, i_hi == len(xs) - 1
    low = float(bounds[0]) if open_low else crossing(i_lo, i_lo - 1)
    high = float(bounds[1]) if open_high else crossing(i_hi, i_hi + 1)
    value = s0 if low <= s0 <= high else float(np.clip(_profile_minimum(xs, ss), low, high))
    return value, low, high, open_low, open_high


def _profile_minimum(xs, ss) -> float:
    """Where the parabola through the profile's lowest point and its two neighbours bottoms
    out (the lowest point itself at the scan's end)."""
    i = int(np.argmin(ss))
    if i in (0, len(xs) - 1):
        return float(xs[i])
    (x0, x1, x2), (y0, y1, y2) = xs[i - 1:i + 2], ss[i - 1:i + 2]
    curvature = (y0 - y1) / (x0 - x1) - (y1 - y2) / (x1 - x2)   # > 0: y1 lies below both
    vertex = 0.5 * (x0 + x1 - (y0 - y1) / (x0 - x1) * (x0 - x2) / curvature)
    return float(np.clip(vertex, x0, x2))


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
    thickness = thickness_from_surfaces(swipes) if "thickness_mm" in fitted_names else None
    if thickness:   # measured by the depth camera: held there, not fitted
        fitted_names.remove("thickness_mm")
        start_papers = [dataclasses.replace(p, thickness_mm=thickness["value_mm"])
                        for p in start_papers]
        say(f"calibrate fit: thickness {thickness['value_mm']:.3f} mm from the surfaces over "
            f"pages {thickness['pages'][0]}-{thickness['pages'][1]}")
    say(f"calibrate fit: {n} swipes in contact ({len(swipes.left_out)} left out), fitting "
        f"{', '.join(fitted_names)} from {', '.join(p.name for p in start_papers)}")
    replay = Replay(swipes, sim_cfg)
    tries = [_fit_from(p, fitted_names, replay, swipes, max_iters, say) for p in start_papers]
    best = min(tries, key=lambda t: t["rms"])
    start_paper, values, widths = best["start"], dict(best["values"]), best["widths"]
    intervals, determined = {}, dict.fromkeys(PROPERTIES, False)
    profile = None
    if "friction_scale" in fitted_names:
        profile = friction_profile(best, fitted_names, replay, swipes, say)
        low, high = profile["interval"]
        values["friction_scale"] = profile["value"]
        determined["friction_scale"] = bool(
            not profile["open_low"] and not profile["open_high"]
            and high - low < 2 * DETERMINED_WITHIN * profile["value"])
        intervals["friction_scale"] = (low, high, "fit, the residual's profile (Young's "
                                       "modulus, grammage and the press offsets refitted at "
                                       "each friction)" + (
            "" if determined["friction_scale"] else "; not determined: the profile stays "
            "within its 95% threshold to the scan's end, or the interval is wider than +-25%"))
    if thickness:
        determined["thickness_mm"] = True
        intervals["thickness_mm"] = (*thickness["interval_mm"], (
            f"measured: the logged surfaces' slope over pages {thickness['pages'][0]}-"
            f"{thickness['pages'][1]} (depth camera, {thickness['swipes']} swipes)"))
    paper, calibration = _paper_with_calibration(start_paper, swipes, values, widths, intervals,
                                                 determined, fitted_names, paths)
    report = dict(swipes=n, left_out=[list(s) for s in swipes.left_out], start=start_paper.name,
                  residual_rms_sigma=best["rms"], sigma_n=float(swipes.sigma[0]),
                  starts={t["start"].name: dict(residual_rms_sigma=t["rms"],
                                                initial_rms_sigma=t["initial_rms"],
                                                seconds=t["seconds"]) for t in tries},
                  values={k: float(v) for k, v in values.items()},
                  half_width_95_jtj={k: float(v) for k, v in widths.items()},
                  friction_profile=profile, thickness_from_surfaces=thickness,
                  determined=determined,
                  press_offsets_m=[float(v) for v in best["offsets"]],
                  measured=swipes.ft.tolist(), fitted=best["fitted"].tolist(),
                  fitted_properties=fitted_names, replays=replay.calls,
                  seconds=time.time() - t0)
    say(f"calibrate fit: done in {report['seconds']:.0f} s, best from {start_paper.name}, rms "
        f"{best['rms']:.2f} sigma")
    return dict(paper=paper, calibration=calibration, report=report)


def _paper_with_calibration(start, swipes, values, widths, intervals, determined, fitted,
                            paths):
    """The fitted paper's JSON dict: Table II's fields, then the `calibration` block.
    `intervals` maps a property to (low, high, source): the friction's profile interval
    (running to the fit's bound on a side where the residual stays flat), the thickness
    measured from depth; a property fitted without an interval keeps its fitted value (with
    the others it reproduces the logged F/T); one not fitted keeps the start paper's value,
    the stated default."""
    from flipbot_jax.papers import CALIBRATION_FORMAT

    scale = dict(static_friction=start.static_friction, kinetic_friction=start.kinetic_friction)
    props = {}
    for name in ("static_friction", "kinetic_friction", *PROPERTIES[1:]):
        key = "friction_scale" if name in scale else name
        k = scale.get(name, 1.0)
        value = float(values[key] * k)
        if key in intervals:
            low, high, source = intervals[key]
            entry = dict(value=value, interval_95=[float(low * k), float(high * k)],
                         source=source)
        elif key in fitted:
            entry = dict(value=value, interval_95=None, source=(
                f"fit, jointly with the friction; not determined by one press depth (J^T J gave "
                f"+- {widths[key]:.3g}, but fits of other logs of one paper scatter far wider)"))
        else:
            entry = dict(value=value, interval_95=None, source=(
                f"default: start paper '{start.name}', the start that fitted the logs best; "
                "not fitted, the swipe does not determine it"))
        props[name] = entry
    if "friction_scale" in intervals:   # the swipe meets the finger's friction, the static's
        props["kinetic_friction"] = dict(
            value=props["kinetic_friction"]["value"], interval_95=None,
            source="fit, scaled with the static friction by the start paper's kinetic / static "
                   "ratio; not determined (the finger's friction follows the static one)")
    paper = dict(name=swipes.paper or "fitted", **{k: v["value"] for k, v in props.items()})
    calibration = dict(format=CALIBRATION_FORMAT, method="calibrate fit: swipes replayed on C "
                       "MuJoCo, fx / fz phase means", logs=[str(p) for p in paths],
                       swipes=len(swipes.page), start=start.name, properties=props)
    return paper, calibration
