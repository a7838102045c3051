"""The experiment table: Markdown laid out like the paper's Table III, CSV, grouped bar chart."""

from __future__ import annotations

import csv
import json
import statistics
from pathlib import Path

from flipbot_jax.evaluation.robot_table import ROBOT_SR, robot_rows

ROW_FIELDS = ("scenario", "paper", "tilt", "method", "physics", "sr", "sr_low", "sr_high", "pph",
              "attempts", "run", "sr_std")
# a table written before runs were numbered lacks them; sr_std: the spread over runs of a mean
OPTIONAL_FIELDS = ("run", "sr_std")
METHOD_ORDER = ("flexflip", "flexflip_surface", "flipbot_no_prop", "flipbot", "exported",
                "fixed")
METHOD_LABEL = {"flexflip": "Flex&Flip", "flexflip_surface": "Flex&Flip (surface)",
                "flipbot_no_prop": "w/o prop", "flipbot": "Flipbot",
                "exported": "exported", "fixed": "fixed action"}
PHYSICS_LABEL = {"c": "C MuJoCo (float64)", "jax": "MJX, JAX pipeline (float32)",
                 "warp": "MuJoCo Warp (float32)", "robot": "the real robot"}


def _order(values, reference):
    return sorted(set(values), key=lambda v: (reference.index(v) if v in reference else 99, v))


def write_csv(rows: list[dict], path: Path) -> None:
    with Path(path).open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=ROW_FIELDS)
        w.writeheader()
        for r in rows:
            w.writerow({k: r.get(k, "") for k in ROW_FIELDS})


def markdown(rows: list[dict], interval: str = "95% interval") -> str:
    """Rows tilt x method, columns scenario x paper, cells 'SR% / PPH' (as Table III)."""
    scen = _order([r["scenario"] for r in rows], ["book", "box", "single"])
    papers = _order([r["paper"] for r in rows], ["printer", "coated", "plastic"])
    methods = _order([r["method"] for r in rows], list(METHOD_ORDER))
    physics = _order([r.get("physics", "c") for r in rows], list(PHYSICS_LABEL))
    tilts = sorted({r["tilt"] for r in rows})
    cols = [(s, p) for s in scen for p in papers]
    cell = {(r["scenario"], r["paper"], r["tilt"], r["method"], r.get("physics", "c")): r
            for r in rows}
    out = []
    for ph in physics:
        out += [f"Physics: {PHYSICS_LABEL.get(ph, ph)}. Cells: success rate "
                + ("(the paper's Table III)." if ph == "robot" else f"[{interval}] / PPH."), "",
                "| tilt | method | " + " | ".join(f"{s} {p}" for s, p in cols) + " |",
                "|---|---|" + "---|" * len(cols)]
        for t in tilts:
            for m in methods:
                cells = []
                for s, p in cols:
                    r = cell.get((s, p, t, m, ph))
                    cells.append("" if r is None else f"{100 * r['sr']:.0f}%" if ph == "robot"
                                 else f"{100 * r['sr']:.0f}% [{100 * r['sr_low']:.0f}, "
                                 f"{100 * r['sr_high']:.0f}] / {r['pph']:.0f}")
                out.append(f"| {t:g} | {METHOD_LABEL.get(m, m)} | " + " | ".join(cells) + " |")
        out.append("")
    return "\n".join(out)


def bar_chart(rows: list[dict], path: Path, interval: str = "95% interval") -> None:
    """Success rate per scene, one panel per scenario, one bar per method, `interval` as
    errors; the robot's success rate (the paper's Table III) as a black mark on its bar."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    first = _order([r.get("physics", "c") for r in rows], list(PHYSICS_LABEL))[0]
    rows = [r for r in rows if r.get("physics", "c") == first]
    scen = _order([r["scenario"] for r in rows], ["book", "box", "single"])
    papers = _order([r["paper"] for r in rows], ["printer", "coated", "plastic"])
    tilts = sorted({float(r["tilt"]) for r in rows})
    methods = _order([r["method"] for r in rows], list(METHOD_ORDER))
    cell = {(r["scenario"], r["paper"], float(r["tilt"]), r["method"]): r for r in rows}
    groups = [(p, t) for p in papers for t in tilts]
    width = 0.8 / len(methods)
    fig, axes = plt.subplots(len(scen), 1, figsize=(max(6.0, 0.9 * len(groups) + 2), 2.8 * len(scen)),
                             squeeze=False)
    x = np.arange(len(groups))
    for ax, s in zip(axes[:, 0], scen):
        for j, m in enumerate(methods):
            got = [cell.get((s, p, t, m)) for p, t in groups]
            sr = np.array([float(r["sr"]) if r else np.nan for r in got])
            lo = np.array([float(r["sr_low"]) if r else np.nan for r in got])
            hi = np.array([float(r["sr_high"]) if r else np.nan for r in got])
            ax.bar(x + (j - (len(methods) - 1) / 2) * width, 100 * sr, width,
                   yerr=100 * np.vstack([sr - lo, hi - sr]), capsize=2, color=f"C{j}",
                   label=METHOD_LABEL.get(m, m))
            robot = np.array([ROBOT_SR.get((s, p, t, m), np.nan) for p, t in groups])
            if np.isfinite(robot).any():
                ax.plot(x + (j - (len(methods) - 1) / 2) * width, 100 * robot, "k_",
                        markersize=11, markeredgewidth=2.5, label="the robot (Table III)")
        ax.set_xticks(x, [f"{p} {t:g}°" for p, t in groups], fontsize=8)
        ax.set_ylabel(f"{s}: SR (%)")
        ax.set_ylim(0, 105)
        ax.grid(axis="y", alpha=0.3)
    handles, labels = axes[0, 0].get_legend_handles_labels()
    labels, handles = zip(*dict(zip(labels, handles)).items())   # the robot's mark once
    fig.legend(handles, labels, fontsize=8, ncol=len(labels), loc="upper right")
    fig.suptitle(f"Simulated experiment table (bars: {interval})", x=0.02, ha="left")
    fig.tight_layout(rect=(0, 0, 1, 0.97))
    fig.savefig(path, dpi=110)
    plt.close(fig)


def read_csv(path: Path) -> list[dict]:
    """The rows of a table.csv written by write_csv, numbers as numbers."""
    with Path(path).open(newline="") as f:
        rows = list(csv.DictReader(f))
    missing = [k for k in ROW_FIELDS if rows and k not in rows[0] and k not in OPTIONAL_FIELDS]
    if missing:
        raise ValueError(f"{path}: not an experiment table, no column {missing[0]!r}")
    for r in rows:
        for k in ("tilt", "sr", "sr_low", "sr_high", "pph"):
            r[k] = float(r[k])
        r["attempts"] = int(r["attempts"])
        if r.get("sr_std", "") != "":
            r["sr_std"] = float(r["sr_std"])
        run = r.get("run", "")
        r["run"] = int(run) if str(run).isdigit() else run
    return rows


PAPER_ORDER = ("flipbot", "flipbot_no_prop", "flexflip")   # the paper's ranking, best first


def largest_zero_shot_gap(sr: dict[tuple[str, float], float]) -> dict | None:
    """The issue's zero-shot gap from {(paper, tilt): SR}: the largest printer SR minus another
    paper's SR at the same tilt, as dict(points, paper, tilt); None without such a pair."""
    gaps = [(sr[("printer", t)] - v, p, t) for (p, t), v in sr.items()
            if p != "printer" and ("printer", t) in sr]
    if not gaps:
        return None
    points, paper, tilt = max(gaps)
    return dict(points=points, paper=paper, tilt=tilt)


def ranking_summary(tables: list[list[dict]]) -> dict:
    """How a set of tables (one per training seed, say) ranks the three methods: on each
    table and on the per-scene mean over them, the scenes where Flipbot >= w/o prop >=
    Flex&Flip, each pair's count, the mean SR (%) per scenario and method, and Flipbot's
    largest book gap from printer paper to an unseen paper (points); key `robot`, the same of
    the paper's Table III over the same scenes."""
    def sr_by_scene(rows):
        return {(r["scenario"], r["paper"], r["tilt"], r["method"]): 100 * r["sr"] for r in rows}

    by_table = [sr_by_scene(t) for t in tables]
    keys = set.intersection(*(set(t) for t in by_table))
    mean = {k: sum(t[k] for t in by_table) / len(by_table) for k in keys}
    scenes = sorted({k[:3] for k in keys if all(k[:3] + (m,) in keys for m in PAPER_ORDER)})
    if not scenes:
        raise ValueError(f"no scene has all of the methods {PAPER_ORDER} in every table")

    def summary(sr):
        at = lambda s, m: sr[s + (m,)]
        holds = {s: at(s, PAPER_ORDER[0]) >= at(s, PAPER_ORDER[1]) >= at(s, PAPER_ORDER[2])
                 for s in scenes}
        pairs = {f"{a}>={b}": sum(at(s, a) >= at(s, b) for s in scenes)
                 for i, a in enumerate(PAPER_ORDER) for b in PAPER_ORDER[i + 1:]}
        book_sr = {(p, t): at((sc, p, t), "flipbot") for (sc, p, t) in scenes if sc == "book"}
        means = {sc: {m: sum(at(s, m) for s in scenes if s[0] == sc)
                      / sum(s[0] == sc for s in scenes) for m in PAPER_ORDER}
                 for sc in sorted({s[0] for s in scenes})}
        return dict(order_holds=sum(holds.values()), pairs=pairs, scenario_means=means,
                    largest_book_zero_shot_gap=largest_zero_shot_gap(book_sr),
                    order_fails=[list(s) for s in scenes if not holds[s]])

    robot = {k: 100 * v for k, v in ROBOT_SR.items()}
    out = dict(scenes=len(scenes), per_table=[summary(t) for t in by_table], mean=summary(mean))
    if all(s + (m,) in robot for s in scenes for m in PAPER_ORDER):
        out["robot"] = summary(robot)   # the same counts on the paper's Table III
    return out


def mean_over_runs(tables: list[list[dict]]) -> list[dict]:
    """Per scene and method, the mean SR and PPH over tables (one per run), the lowest and
    highest run's SR as the interval, the attempts summed; rows of methods that do not depend
    on the run (Flex&Flip) are the same in every table and stay as they are."""
    groups: dict = {}
    for table in tables:
        for r in table:
            key = (r["scenario"], r["paper"], r["tilt"], r["method"], r.get("physics", "c"))
            groups.setdefault(key, []).append(r)
    out = []
    for (scenario, paper, tilt, method, physics), rs in groups.items():
        if all(r.get("run", "") == "" for r in rs):
            out.append(dict(rs[0], run=""))
            continue
        sr = [r["sr"] for r in rs]
        out.append(dict(scenario=scenario, paper=paper, tilt=tilt, method=method,
                        physics=physics, sr=statistics.fmean(sr), sr_low=min(sr),
                        sr_high=max(sr), sr_std=statistics.stdev(sr) if len(sr) > 1 else 0.0,
                        pph=statistics.fmean(r["pph"] for r in rs),
                        attempts=sum(r["attempts"] for r in rs), run="mean"))
    return out


def write_table(rows: list[dict], out: Path, title: str = "Simulated experiment table",
                interval: str = "95% interval") -> dict:
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    paths = dict(csv=out / "table.csv", markdown=out / "table.md", chart=out / "table.png")
    write_csv(rows, paths["csv"])
    robot = [r for r in robot_rows() if (r["scenario"], r["paper"], r["tilt"]) in
             {(q["scenario"], q["paper"], float(q["tilt"])) for q in rows}]
    paths["markdown"].write_text(
        f"# {title}\n\n" + markdown(rows, interval)
        + ("\n## The robot, the same scenes\n\n" + markdown(robot) if robot else ""))
    bar_chart(rows, paths["chart"], interval)
    return {k: str(v) for k, v in paths.items()}


def write_all(rows: list[dict], out: Path) -> dict:
    """The table of `rows` in `out`; rows of several runs (`run` 0, 1, ...) give one table per
    run in out/run_K, their mean in `out` and the ranking counts in out/summary.json."""
    runs = sorted({r["run"] for r in rows if r.get("run", "") != ""})
    if not runs:
        return write_table(rows, out)
    tables = [[r for r in rows if r.get("run", "") in ("", k)] for k in runs]
    for k, table in zip(runs, tables):
        write_table(table, Path(out) / f"run_{k}", f"Simulated experiment table, run {k}")
    paths = write_table(mean_over_runs(tables), out,
                        f"Simulated experiment table, mean over {len(runs)} runs",
                        interval="lowest, highest run")
    try:
        summary = ranking_summary(tables)
    except ValueError as err:   # not every method of the ranking was evaluated
        summary = dict(error=str(err))
    summary_path = Path(out) / "summary.json"
    summary_path.write_text(json.dumps(summary, indent=1))
    return paths | {"summary": str(summary_path)}
