"""Paper types (the paper's Table II) and user-defined papers from JSON.

Each paper is a set of measured physical properties. How they become simulation parameters is
in `flipbot_jax/scene.py` (`paper_physics`), documented in the README.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

from flipbot_jax import config_io

PAPER_FIELDS = (
    "name",
    "static_friction",
    "kinetic_friction",
    "youngs_modulus_gpa",
    "density_gsm",
    "thickness_mm",
)

# (lower, upper) physically sensible bounds for each numeric field.
_BOUNDS = {
    "static_friction": (0.01, 2.0),
    "kinetic_friction": (0.01, 2.0),
    "youngs_modulus_gpa": (0.01, 50.0),
    "density_gsm": (5.0, 2000.0),
    "thickness_mm": (0.01, 1.0),
}


@dataclasses.dataclass(frozen=True)
class Paper:
    """Measured properties of one paper type (Table II of the paper)."""

    name: str
    static_friction: float
    kinetic_friction: float
    youngs_modulus_gpa: float
    density_gsm: float
    thickness_mm: float

    def __post_init__(self):
        if not isinstance(self.name, str) or not self.name:
            raise ValueError("paper field 'name' must be a non-empty string")
        for field, (lo, hi) in _BOUNDS.items():
            value = getattr(self, field)
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ValueError(f"paper field '{field}' must be a number, got {value!r}")
            if not math.isfinite(value) or not lo <= value <= hi:
                raise ValueError(f"paper field '{field}' = {value} is outside [{lo}, {hi}]")

    def bending_stiffness(self, width_m: float) -> float:
        """EI = E w t^3 / 12 of a strip of the given width, in N m^2."""
        t = self.thickness_mm * 1e-3
        return self.youngs_modulus_gpa * 1e9 * width_m * t**3 / 12.0


# Table II of the paper (means). Standard deviations are used for randomisation in scene.py.
PRINTER = Paper("printer", 0.462, 0.417, 2.84, 102.5, 0.096)
COATED = Paper("coated", 0.283, 0.174, 2.62, 59.8, 0.057)
PLASTIC = Paper("plastic", 0.334, 0.259, 1.54, 385.4, 0.151)
BUILTIN_PAPERS = {p.name: p for p in (PRINTER, COATED, PLASTIC)}

# Relative standard deviations of Table II, used as default randomisation widths.
RELATIVE_STD = {
    "printer": dict(static_friction=0.019, kinetic_friction=0.13, youngs_modulus_gpa=0.06,
                    density_gsm=0.023, thickness_mm=0.063),
    "coated": dict(static_friction=0.037, kinetic_friction=0.13, youngs_modulus_gpa=0.053,
                   density_gsm=0.016, thickness_mm=0.21),
    "plastic": dict(static_friction=0.02, kinetic_friction=0.10, youngs_modulus_gpa=0.15,
                    density_gsm=0.005, thickness_mm=0.11),
}


CALIBRATION_FORMAT = "flipbot_jax.paper_calibration/1"


def check_calibration(block, paper: dict) -> None:
    """The optional `calibration` block of a paper JSON (`python -m flipbot_jax.calibrate
    fit` writes it): its format, and for each property it lists a value equal to the paper's,
    a 95% interval around it (or null where the swipe did not determine it) and its source. It
    records where the values came from; the physics reads the paper's fields only."""
    if not isinstance(block, dict) or block.get("format") != CALIBRATION_FORMAT:
        raise ValueError(f"paper field 'calibration' must be an object with format "
                         f"{CALIBRATION_FORMAT!r}, got "
                         f"{block.get('format') if isinstance(block, dict) else block!r}")
    props = block.get("properties")
    if not isinstance(props, dict):
        raise ValueError("paper field 'calibration' lacks its 'properties' object")
    for name, entry in props.items():
        where = f"paper calibration of '{name}'"
        if name not in PAPER_FIELDS[1:]:
            raise ValueError(f"{where}: not a paper property")
        if not isinstance(entry, dict) or "value" not in entry or "source" not in entry:
            raise ValueError(f"{where} needs 'value', 'interval_95' and 'source'")
        if entry["value"] != paper.get(name):
            raise ValueError(f"{where}: value {entry['value']!r} is not the paper's "
                             f"{paper.get(name)!r}")
        iv = entry.get("interval_95")
        if iv is not None and not (isinstance(iv, list) and len(iv) == 2 and all(
                isinstance(v, (int, float)) and math.isfinite(v) for v in iv)
                and iv[0] <= entry["value"] <= iv[1]):
            raise ValueError(f"{where}: interval_95 must be null or [low, high] around the "
                             f"value, got {iv!r}")


def paper_from_dict(data: dict) -> Paper:
    """Build a Paper from a dict with the fields of PAPER_FIELDS and, optionally, the
    `calibration` block of a fitted paper (check_calibration)."""
    if not isinstance(data, dict):
        raise ValueError(f"paper must be a JSON object, got {type(data).__name__}")
    missing = [f for f in PAPER_FIELDS if f not in data]
    if missing:
        raise ValueError(f"paper is missing field(s): {', '.join(missing)}")
    if "calibration" in data:
        check_calibration(data["calibration"], data)
    extra = sorted(set(data) - set(PAPER_FIELDS) - {"calibration"})
    if extra:
        raise ValueError(f"paper has unknown field(s): {', '.join(extra)}")
    return Paper(**{f: data[f] for f in PAPER_FIELDS})


def load_paper(name_or_path: str) -> Paper:
    """A built-in paper by name, or a user-defined paper from a JSON file."""
    if name_or_path in BUILTIN_PAPERS:
        return BUILTIN_PAPERS[name_or_path]
    path = Path(name_or_path)
    if path.suffix.lower() == ".json" or path.exists():
        if not path.is_file():
            raise ValueError(f"paper file '{name_or_path}' does not exist")
        return paper_from_dict(config_io.read_json(path, f"paper file '{name_or_path}'"))
    raise ValueError(
        f"unknown paper '{name_or_path}': use one of {sorted(BUILTIN_PAPERS)} or a JSON file")
