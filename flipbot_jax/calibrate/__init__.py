"""Calibration from swipe logs: a simulator of the user's own paper.

    python -m flipbot_jax.calibrate simulate PAPER --scenario book --tilt 0 --swipes 20 \\
        --seed 0 --out LOGS
    python -m flipbot_jax.calibrate fit LOGS/swipes.jsonl ... --out mypaper.json

`simulate` (simulate.py) writes simulated logs of any paper in the robot's format; `fit`
(fit.py) replays logged swipes on C MuJoCo and fits the paper's properties the swipe
determines, writing a paper JSON that train.py, eval.py and the benchmarks accept, with a
`calibration` block (each property's value, 95% interval and source), and a report
(report.json, report.png, report.html) beside it.
"""

from flipbot_jax.calibrate.cli import main
from flipbot_jax.calibrate.fit import fit
from flipbot_jax.calibrate.simulate import simulate

__all__ = ["fit", "main", "simulate"]
