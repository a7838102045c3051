"""How experiment tables rank the three methods, one table per training seed:

    python bench/table_summary.py runs/eval_pts2/table.csv runs/eval_pts_s1/table.csv runs/eval_pts_s2/table.csv

Prints one JSON object: the number of scenes, and for each table and for the per-scene mean
over the tables the scenes where Flipbot >= w/o prop >= Flex&Flip (`order_holds`, and the
scenes where it fails), each pair's count, the mean SR (%) per scenario and method, and
Flipbot's largest book gap from printer paper to coated or plastic
(`flipbot_jax.evaluation.table.ranking_summary`).
A table without a method (eval.py --no-flexflip) takes it from the tables that have it, if
they give the same rows (Flex&Flip does not depend on training).
"""

from __future__ import annotations

import argparse
import json
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from flipbot_jax.evaluation.table import read_csv, ranking_summary  # noqa: E402


def fill_untrained(tables: list[list[dict]], method: str = "flexflip") -> list[list[dict]]:
    """Each table without `method` gets its rows from the tables that have it, which must agree."""
    have = [[r for r in t if r["method"] == method] for t in tables]
    given = [h for h in have if h]
    if not given:
        return tables
    key = lambda r: (r["scenario"], r["paper"], r["tilt"])
    ref = {key(r): r for r in given[0]}
    for h in given[1:]:
        for r in h:
            if key(r) in ref and ref[key(r)]["sr"] != r["sr"]:
                raise ValueError(f"the tables' {method} rows differ at {key(r)}: "
                                 f"{ref[key(r)]['sr']} and {r['sr']}")
    return [t if h else t + list(ref.values()) for t, h in zip(tables, have)]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("tables", nargs="+", help="table.csv files written by eval.py")
    args = ap.parse_args(argv)
    print(json.dumps(ranking_summary(fill_untrained([read_csv(p) for p in args.tables]))))
    return 0


if __name__ == "__main__":
    sys.exit(main())
