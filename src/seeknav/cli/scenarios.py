"""``seeknav scenarios``: list the shipped scenarios."""

from __future__ import annotations

import argparse

from seeknav.cli.common import describe, add_json, print_json


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("scenarios", help="list the shipped scenarios", description=describe(__doc__))
    add_json(p)
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from seeknav.sim.scenario import load_scenario, scenario_names

    rows = []
    for name in scenario_names():
        s = load_scenario(name)
        rows.append({"name": name, "robot": s.robot.kind, "landmarks": [p.name for p in s.world.posters],
                     "goals": len(s.goals), "description": s.description})
    if args.json:
        print_json(rows)
    else:
        for r in rows:
            print(f"{r['name']:<22} {r['robot']:<12} {r['description']}")
    return 0
