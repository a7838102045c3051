"""Frozen Flipbot policy for the robot controller: NumPy and the standard library only.

    from flipbot_policy import Policy
    policy = Policy.load("EXPORT_DIR")
    action = policy.act(depth_crop, ft)   # depth (60, 60) in m; ft (6,) N, N, N, N*m, N*m, N*m
    action.x_mm, action.z_mm, action.theta_deg, action.close

Loading checks the weights' SHA-256 against the manifest, loads them without pickle, and
refuses missing or extra arrays, wrong shapes or dtypes, and non-finite values. `act` refuses
wrong shapes, non-finite readings and readings outside the sensors' range.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

FORMAT = "flipbot_policy/1"


class PolicyError(ValueError):
    """The export folder or an input is not acceptable."""


@dataclass(frozen=True)
class Action:
    x_mm: float
    z_mm: float
    theta_deg: float
    close: bool


class Policy:
    def __init__(self, manifest: dict, weights: dict):
        self.manifest = manifest
        self.weights = weights
        net = manifest["network"]
        self.layers = [(weights[f"{name}/kernel"], weights[f"{name}/bias"])
                       for name in net["layers"]]
        norm = manifest["observation"]["normalisation"]
        self.norm_mean = weights["normalizer/mean"]
        self.norm_std = weights["normalizer/std"]
        self.clip = float(norm["clip"])
        self.no_prop = bool(manifest["observation"]["no_prop"])
        grid = manifest["action"]["grid"]
        self.axes = [np.asarray(grid[k], dtype=np.float64) for k in
                     ("x_mm", "z_mm", "theta_deg", "close")]
        obs = manifest["observation"]
        self.depth_shape = tuple(obs["depth"]["shape"])
        self.depth_range = tuple(obs["depth"]["range_m"])
        self.ft_range = np.asarray(obs["ft"]["range"], dtype=np.float64)

    # --- loading -----------------------------------------------------------------------------
    @classmethod
    def load(cls, folder) -> "Policy":
        folder = Path(folder)
        try:
            manifest = json.loads((folder / "manifest.json").read_text())
        except (OSError, json.JSONDecodeError) as err:
            raise PolicyError(f"cannot read {folder / 'manifest.json'}: {err}") from None
        if manifest.get("format") != FORMAT:
            raise PolicyError(f"manifest format is {manifest.get('format')!r}, expected {FORMAT!r}")
        path = folder / "weights.npz"
        try:
            blob = path.read_bytes()
        except OSError as err:
            raise PolicyError(f"cannot read {path}: {err}") from None
        digest = hashlib.sha256(blob).hexdigest()
        if digest != manifest["weights_sha256"]:
            raise PolicyError(f"weights.npz SHA-256 {digest} does not match the manifest's "
                              f"{manifest['weights_sha256']}: the file was changed")
        try:
            with np.load(path, allow_pickle=False) as npz:
                weights = {k: npz[k] for k in npz.files}
        except ValueError as err:
            raise PolicyError(f"weights.npz holds a non-numeric (pickled) array: {err}") from None
        expected = manifest["arrays"]
        missing = sorted(set(expected) - set(weights))
        extra = sorted(set(weights) - set(expected))
        if missing or extra:
            raise PolicyError(f"weights.npz arrays differ from the manifest: missing {missing}, "
                              f"extra {extra}")
        for name, spec in expected.items():
            a = weights[name]
            if list(a.shape) != spec["shape"] or str(a.dtype) != spec["dtype"]:
                raise PolicyError(f"array {name} has shape {list(a.shape)} dtype {a.dtype}, "
                                  f"manifest says {spec['shape']} {spec['dtype']}")
            if not np.isfinite(a).all():
                raise PolicyError(f"array {name} holds non-finite values")
        return cls(manifest, weights)

    # --- acting ------------------------------------------------------------------------------
    def check_inputs(self, depth, ft) -> tuple[np.ndarray, np.ndarray]:
        depth = np.asarray(depth, dtype=np.float64)
        ft = np.asarray(ft, dtype=np.float64)
        if depth.shape != self.depth_shape:
            raise PolicyError(f"depth crop must have shape {self.depth_shape}, got {depth.shape}")
        if ft.shape != (6,):
            raise PolicyError(f"ft must have shape (6,), got {ft.shape}")
        d_min, d_max = depth.min(), depth.max()   # NaN or inf anywhere shows in these
        if not (math.isfinite(d_min) and math.isfinite(d_max)):
            raise PolicyError("depth crop holds non-finite values")
        if not np.isfinite(ft).all():
            raise PolicyError("ft holds non-finite values")
        lo, hi = self.depth_range
        if d_min < lo or d_max > hi:
            raise PolicyError(f"depth crop outside the camera's range [{lo}, {hi}] m")
        over = np.abs(ft) > self.ft_range
        if over.any():
            names = ["fx", "fy", "fz", "mx", "my", "mz"]
            bad = [names[i] for i in np.nonzero(over)[0]]
            raise PolicyError(f"F/T reading outside the sensor's range: {', '.join(bad)}")
        return depth, ft

    def pre_grid(self, depth, ft) -> np.ndarray:
        """(4,) tanh of the actor's mean: the action in [-1, 1] before the grid."""
        depth, ft = self.check_inputs(depth, ft)
        if self.no_prop:
            ft = np.zeros(6)
        # float32 throughout, as the trained network ran
        x = np.concatenate([[depth.mean()], ft]).astype(np.float32)
        x = np.clip((x - self.norm_mean) / self.norm_std, -self.clip, self.clip)
        n = len(self.layers)
        for i, (w, b) in enumerate(self.layers):
            x = x @ w + b
            if i < n - 1:
                x = np.maximum(x, 0.0)
        mean = x[: len(x) // 2]
        return np.tanh(mean).astype(np.float64)

    def act(self, depth, ft) -> Action:
        a = self.pre_grid(depth, ft)
        values = []
        for u, axis in zip(a, self.axes):
            lo, hi = axis[0], axis[-1]
            v = lo + (min(max(u, -1.0), 1.0) + 1.0) * 0.5 * (hi - lo)
            values.append(float(axis[np.argmin(np.abs(axis - v))]))
        x, z, th, close = values
        if not all(math.isfinite(v) for v in values):
            raise PolicyError("the network produced a non-finite action")
        return Action(x_mm=x, z_mm=z, theta_deg=th, close=bool(close >= 0.5))
