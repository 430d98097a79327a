"""python -m addon stress: the numerical stress suite, every case with every method."""
from __future__ import annotations

import sys
from pathlib import Path

from ...commands.common import check_pages


def add_parser(sub):
    from .. import stress
    p = sub.add_parser("stress", help="the numerical stress suite: every case with every method")
    p.add_argument("--out", default="out/stress", help="folder for report.json and report.md")
    p.add_argument("--cases", nargs="+", choices=[c.name for c in stress.CASES], help="only these cases")
    p.add_argument("--readme", nargs="+", metavar="PAGE",
                   help="rewrite the stress sections these Markdown files hold (the README's summary line, the "
                        "table in docs/benchmark.md)")
    return p


def run(args) -> int:
    from ...core.fileio import check_folder
    from .. import stress
    from ..report import replace_sections
    check_pages(args.readme, "stress sections")
    check_folder(Path(args.out), "--out")       # a read-only disk is one line now, not after the cases ran
    cases = [c for c in stress.CASES if not args.cases or c.name in args.cases]
    report = stress.run(Path(args.out), cases, progress=lambda s: print(f"stress: {s} ...", file=sys.stderr))
    print(stress.summary(report))
    if args.readme:
        command = "python -m addon stress --out {} --readme {}".format(args.out, " ".join(args.readme))
        replace_sections(args.readme, {
            "stress": stress.summary(report) + f"\n\nMade by `{command}`.",
            "stress-summary": lambda page: stress.headline(report, Path(args.out) / "report.md", page, command)})
    return 0 if report["passed"] else 1
