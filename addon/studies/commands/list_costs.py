"""python -m addon list-costs: the CPU an instanced frame's lists cost, a full build against one
object's move (studies/list_costs.py; docs/performance.md and the README quote it)."""
from __future__ import annotations


def add_parser(sub):
    return sub.add_parser("list-costs", help="the CPU an instanced frame's lists cost: the full build against a "
                                             "move of one object, 100 to 10,000 objects")


def run(args) -> int:
    from .. import list_costs
    print(list_costs.table(list_costs.measure()))
    return 0
