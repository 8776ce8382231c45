"""``handgrasp grasp-types``: the shipped grasp types of the GRASP taxonomy."""

from __future__ import annotations

import argparse


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "grasp-types", help="list the grasp types (GRASP taxonomy) that solve and contacts take",
        description="List the shipped grasp types of the GRASP taxonomy (Feix et al. 2016): "
        "name, category, opposition, thumb, the parts that touch and the object it suits.")
    p.add_argument("--json", action="store_true", help="print the types' data as JSON (a list "
                   "of grasp types: docs/formats.md, 'Grasp types')")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    import json

    from ..scenarios.grasp_types import grasp_types

    types = grasp_types()
    if args.json:
        print(json.dumps([t.to_json() for t in types.values()], indent=1))
        return 0
    for t in types.values():
        lo, hi = (round(x * 1e3, 1) for x in t.size_m)
        print(f"{t.name:20s} #{t.feix_number:<3d} {t.category:12s} {t.opposition:4s} "
              f"thumb {t.thumb:8s} {'/'.join(t.shapes)} {lo:g}-{hi:g} mm "
              f"(object {t.object}): touch {', '.join(t.touch)}")
    return 0
