"""The swipe log: what each swipe of the robot (or the simulator) recorded, for calibration.

NumPy and the standard library only: it is copied into every export folder, so the robot's
controller writes logs while it works. A log is JSON lines: a header, then one line per swipe.

    {"format": "flipbot_jax.swipe_log/1", "units": {...}, "ft_frame": "sensor",
     "ft_rate_hz": 100.0, "ft_bias": "...", "paper": "my paper", "note": "..."}
    {"swipe": 0, "scenario": "book", "tilt_deg": 0.0, "page": 3, "surface_m": 0.0071,
     "commanded": {"press_m": 0.0015, ...} or {"t_s": [...], "x_m": [...], "z_m": [...]},
     "ft": {"t_s": [...], "values": [[fx, fy, fz, mx, my, mz], ...]}, "spot": 3}

Units are those of `UNITS` (N, N*m, m, s, deg) and the F/T is in the sensor's frame; a header
declaring others is refused. `surface_m` is the stack's height under the swipe as the depth
camera gave it. `commanded` is the gripper's commanded trajectory, or the swipe's parameters
when the trajectory follows from them. `spot` (optional, an integer) marks presses made at one
place of the stack from one look: a swipe and its second, deeper press (the probe that
`examples/robot_loop.py --probe-press` records) share it, so a fit gives them one depth error.
Each line is written whole and flushed, so a log cut
short by a crash keeps every swipe before its last line.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

import numpy as np

FORMAT = "flipbot_jax.swipe_log/1"
UNITS = {"force": "N", "torque": "N*m", "length": "m", "time": "s", "angle": "deg"}
FT_FRAME = "sensor"
SCENARIOS = ("book", "box", "single")
HEADER_FIELDS = ("format", "units", "ft_frame", "ft_rate_hz")
SWIPE_FIELDS = ("swipe", "scenario", "tilt_deg", "page", "surface_m", "commanded", "ft")
TRAJECTORY_KEYS = ("t_s", "x_m", "z_m")


class SwipeLogError(ValueError):
    """A swipe log (or a record for one) that this version cannot read; says what is wrong."""


def _finite_number(value, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise SwipeLogError(f"{where} must be a finite number, got {value!r}")
    return float(value)


def check_header(header) -> dict:
    """The header, or SwipeLogError naming what is missing or other than this format."""
    if not isinstance(header, dict):
        raise SwipeLogError("the first line must be the log's header (a JSON object)")
    missing = [f for f in HEADER_FIELDS if f not in header]
    if missing:
        raise SwipeLogError(f"header lacks {', '.join(missing)}")
    if header["format"] != FORMAT:
        raise SwipeLogError(f"header format {header['format']!r} is not one this version reads "
                            f"({FORMAT!r})")
    units = header["units"]
    if not isinstance(units, dict):
        raise SwipeLogError("header field 'units' must be an object")
    for quantity, unit in UNITS.items():
        if units.get(quantity) != unit:
            raise SwipeLogError(f"header declares {quantity} in {units.get(quantity)!r}; "
                                f"this version reads {unit!r} only")
    if header["ft_frame"] != FT_FRAME:
        raise SwipeLogError(f"header declares the F/T in frame {header['ft_frame']!r}; this "
                            f"version reads the {FT_FRAME!r} frame only")
    if _finite_number(header["ft_rate_hz"], "header field 'ft_rate_hz'") <= 0:
        raise SwipeLogError("header field 'ft_rate_hz' must be positive")
    return header


def _series(values, where: str, shape_tail=()) -> np.ndarray:
    try:
        a = np.asarray(values, dtype=float)
    except (TypeError, ValueError):
        raise SwipeLogError(f"{where} must be numbers") from None
    if a.ndim != 1 + len(shape_tail) or a.shape[1:] != tuple(shape_tail) or len(a) == 0:
        raise SwipeLogError(f"{where} must have shape (n{''.join(f', {s}' for s in shape_tail)}),"
                            f" got {a.shape}")
    if not np.isfinite(a).all():
        raise SwipeLogError(f"{where} holds NaN or infinite readings")
    return a


def check_swipe(record, index: int | None = None) -> dict:
    """One swipe's record with its series as arrays, or SwipeLogError naming the field."""
    where = "swipe" if index is None else f"swipe {index}"
    if not isinstance(record, dict):
        raise SwipeLogError(f"{where}: a record must be a JSON object")
    missing = [f for f in SWIPE_FIELDS if f not in record]
    if missing:
        raise SwipeLogError(f"{where} lacks {', '.join(missing)}")
    if record["scenario"] not in SCENARIOS:
        raise SwipeLogError(f"{where}: unknown scenario {record['scenario']!r} (one of "
                            f"{list(SCENARIOS)})")
    tilt = _finite_number(record["tilt_deg"], f"{where} field 'tilt_deg'")
    if not 0 <= tilt <= 90:
        raise SwipeLogError(f"{where} field 'tilt_deg' must be in [0, 90], got {tilt}")
    page = record["page"]
    if isinstance(page, bool) or not isinstance(page, int) or page < 0:
        raise SwipeLogError(f"{where} field 'page' must be an integer >= 0, got {page!r}")
    _finite_number(record["surface_m"], f"{where} field 'surface_m'")
    spot = record.get("spot")
    if spot is not None and (isinstance(spot, bool) or not isinstance(spot, int) or spot < 0):
        raise SwipeLogError(f"{where} field 'spot' must be an integer >= 0, got {spot!r}")
    commanded = record["commanded"]
    if not isinstance(commanded, dict) or not commanded:
        raise SwipeLogError(f"{where} field 'commanded' must be the trajectory "
                            f"({', '.join(TRAJECTORY_KEYS)}) or the swipe's parameters")
    if "t_s" in commanded:
        lengths = {len(_series(commanded.get(k), f"{where} commanded '{k}'"))
                   for k in TRAJECTORY_KEYS}
        if len(lengths) != 1:
            raise SwipeLogError(f"{where}: the commanded trajectory's series differ in length")
    else:
        for k, v in commanded.items():
            _finite_number(v, f"{where} commanded '{k}'")
    ft = record["ft"]
    if not isinstance(ft, dict) or "t_s" not in ft or "values" not in ft:
        raise SwipeLogError(f"{where} field 'ft' must hold 't_s' and 'values'")
    t = _series(ft["t_s"], f"{where} ft 't_s'")
    values = _series(ft["values"], f"{where} ft 'values'", (6,))
    if len(t) != len(values):
        raise SwipeLogError(f"{where}: ft 't_s' has {len(t)} times, 'values' {len(values)} "
                            "readings")
    if np.any(np.diff(t) <= 0):
        raise SwipeLogError(f"{where}: ft 't_s' must increase")
    return dict(record, ft=dict(t_s=t, values=values))


def read_log(path, min_swipes: int = 1) -> tuple[dict, list[dict]]:
    """(header, swipes) of a log file, every line checked; SwipeLogError names the file, the
    line and what is wrong. A last line cut short (a crash while writing) is refused too."""
    path = Path(path)
    try:
        lines = path.read_text().splitlines()
    except OSError as err:
        raise SwipeLogError(f"{path}: cannot read the log ({err.strerror})") from None
    records = []
    for n, line in enumerate(lines, 1):
        if not line.strip():
            continue
        try:
            records.append(json.loads(line))
        except json.JSONDecodeError:
            raise SwipeLogError(f"{path} line {n} is not JSON (a line cut short?)") from None
    if not records:
        raise SwipeLogError(f"{path} is empty")
    try:
        header = check_header(records[0])
        swipes = [check_swipe(r, i) for i, r in enumerate(records[1:])]
    except SwipeLogError as err:
        raise SwipeLogError(f"{path}: {err}") from None
    if len(swipes) < min_swipes:
        raise SwipeLogError(f"{path} holds {len(swipes)} swipes, fewer than the {min_swipes} "
                            "needed")
    return header, swipes


def _jsonable(x):
    if isinstance(x, dict):
        return {k: _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple, np.ndarray)):
        return [_jsonable(v) for v in x]
    if isinstance(x, np.generic):
        return x.item()
    return x


class SwipeLog:
    """Writes a swipe log: the header when opened (an existing file is refused), then one
    checked line per `record`, flushed to disk before it returns."""

    def __init__(self, path, ft_rate_hz: float, paper: str | None = None, note: str = "",
                 ft_bias: str = "zeroed in free air before the swipe (hovering, fingers open)"):
        header = dict(format=FORMAT, units=dict(UNITS), ft_frame=FT_FRAME,
                      ft_rate_hz=float(ft_rate_hz), ft_bias=ft_bias, paper=paper, note=note)
        check_header(header)
        self.path = Path(path)
        self._file = self.path.open("x")
        self._swipes = 0
        self._write(header)

    def _write(self, obj) -> None:
        self._file.write(json.dumps(_jsonable(obj)) + "\n")
        self._file.flush()
        os.fsync(self._file.fileno())

    def record(self, scenario: str, tilt_deg: float, page: int, surface_m: float,
               commanded: dict, ft_t_s, ft_values, spot: int | None = None) -> None:
        """Append one swipe (checked first: a bad reading raises and writes nothing); `spot`
        groups the presses made at one place from one look."""
        rec = dict(swipe=self._swipes, scenario=scenario, tilt_deg=float(tilt_deg),
                   page=int(page), surface_m=float(surface_m), commanded=_jsonable(commanded),
                   ft=dict(t_s=_jsonable(ft_t_s), values=_jsonable(ft_values)))
        if spot is not None:
            rec["spot"] = spot
        check_swipe(rec, self._swipes)
        self._write(rec)
        self._swipes += 1

    def close(self) -> None:
        self._file.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
