"""Comma-separated integer lists on the benchmarks' command lines."""

from __future__ import annotations


def int_list(text: str, flag: str, minimum: int) -> list[int]:
    """'4096,16384' -> [4096, 16384]; SystemExit naming `flag` unless every value >= minimum."""
    try:
        values = [int(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise SystemExit(f"{flag} must be comma-separated integers, got {text!r}")
    if not values or min(values) < minimum:
        raise SystemExit(f"{flag} must list integers >= {minimum}, got {text!r}")
    return values
