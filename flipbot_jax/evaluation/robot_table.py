"""The paper's Table III: the real robot's success rate per scene and method, the reference
every simulated table is read against (charts mark it, summaries count its ranking)."""

from __future__ import annotations

TILTS = (0.0, 30.0, 60.0)
COLUMNS = (("book", "printer"), ("book", "coated"), ("book", "plastic"),
           ("box", "printer"), ("box", "coated"), ("box", "plastic"),
           ("single", "printer"), ("single", "coated"), ("single", "plastic"))
# success rate (%) per tilt and method, in COLUMNS' order
_SR = {
    (0.0, "flexflip"): (72, 77, 52, 69, 82, 49, 83, 91, 74),
    (0.0, "flipbot_no_prop"): (85, 93, 66, 81, 91, 60, 95, 98, 85),
    (0.0, "flipbot"): (94, 96, 82, 90, 94, 68, 99, 98, 92),
    (30.0, "flexflip"): (76, 74, 44, 62, 72, 42, 80, 87, 76),
    (30.0, "flipbot_no_prop"): (88, 87, 63, 84, 88, 55, 85, 92, 86),
    (30.0, "flipbot"): (93, 91, 72, 88, 91, 62, 92, 95, 90),
    (60.0, "flexflip"): (64, 56, 47, 56, 58, 38, 84, 82, 83),
    (60.0, "flipbot_no_prop"): (76, 72, 62, 77, 70, 58, 86, 85, 91),
    (60.0, "flipbot"): (84, 82, 70, 82, 80, 66, 96, 92, 94),
}
ROBOT_SR = {(scenario, paper, tilt, method): sr / 100
            for (tilt, method), row in _SR.items()
            for (scenario, paper), sr in zip(COLUMNS, row)}


def robot_rows() -> list[dict]:
    """Table III as table rows (sr only; no interval, PPH or attempts are compared)."""
    return [dict(scenario=s, paper=p, tilt=t, method=m, physics="robot", sr=sr, sr_low=sr,
                 sr_high=sr, pph=float("nan"), attempts=0, run="")
            for (s, p, t, m), sr in ROBOT_SR.items()]
