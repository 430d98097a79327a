"""The registry of `python -m addon`: every module of addon/studies/commands is a command named
after it that answers --help, listed apart from what ships; no study runs any other way, and the
pages name their commands as the registry spells them."""
import ast
import importlib
import pkgutil
import re
from pathlib import Path

import addon.studies.commands
from addon.__main__ import SHIPPED, STUDIES, build_parser
from tests.helpers import run_main

ROOT = Path(__file__).resolve().parents[2]
STUDY_COMMANDS = [m.name for m in pkgutil.iter_modules(addon.studies.commands.__path__)
                  if hasattr(importlib.import_module(f"addon.studies.commands.{m.name}"), "add_parser")]


def _choices():
    return build_parser()._subparsers._group_actions[0].choices


def test_every_module_of_the_studies_commands_is_registered_under_its_own_name():
    assert len(STUDY_COMMANDS) > 10 and "common" not in STUDY_COMMANDS
    assert sorted(STUDY_COMMANDS) == sorted(name.rsplit(".", 1)[1] for name in STUDIES)
    choices = _choices()
    for module in STUDY_COMMANDS:
        assert module.replace("_", "-") in choices, f"studies/commands/{module}.py is not `{module.replace('_', '-')}`"
    assert len(choices) == len(SHIPPED) + len(STUDIES)


def test_every_study_command_answers_help_and_the_top_help_lists_the_studies_apart():
    for module in STUDY_COMMANDS:
        name = module.replace("_", "-")
        code, out, err = run_main(name, "--help")
        assert code == 0 and out.startswith(f"usage: python -m addon {name} "), (name, err)
    code, out, _ = run_main("--help")
    shipped, studies = out.split("\nstudies (", 1)
    for module in STUDY_COMMANDS:
        name = module.replace("_", "-")
        assert re.search(rf"^  {name} ", studies, re.M) and not re.search(rf"^ +{name} ", shipped, re.M), name
    for name in ("render", "compare", "mesh", "preview"):
        assert re.search(rf"^ +{name} ", shipped, re.M) and not re.search(rf"^  {name} ", studies, re.M)


def test_no_study_runs_as_a_module_of_its_own():
    """`python -m addon STUDY` is the one way in: no study keeps a `__main__` block or a main() of its own."""
    offenders = []
    for f in sorted((ROOT / "addon" / "studies").glob("*.py")):
        tree = ast.parse(f.read_text())
        for node in tree.body:
            if isinstance(node, ast.If) and "__main__" in ast.unparse(node.test):
                offenders.append(f"{f.name}:{node.lineno}: a __main__ block")
            if isinstance(node, ast.FunctionDef) and node.name == "main":
                offenders.append(f"{f.name}:{node.lineno}: def main")
    assert not offenders, "\n".join(offenders)


def test_every_page_names_a_registered_command():
    """The commands quoted in the README, docs/ and the studies' docstrings (the generated pages' "made
    by" lines among them) are commands of the registry, spelt as it spells them."""
    choices = set(_choices())
    pages = [ROOT / "README.md", ROOT / "farm" / "README.md", *sorted((ROOT / "docs").rglob("*.md")),
             *sorted((ROOT / "addon" / "studies").rglob("*.py"))]
    unknown = []
    for page in pages:
        for m in re.finditer(r"python\s+-m\s+addon(\.studies\.\w+|\s+[a-z][a-z_-]*)", page.read_text()):
            name = m.group(1).strip()
            if name not in choices:
                unknown.append(f"{page.relative_to(ROOT)}: python -m addon{m.group(1)}")
    assert not unknown, "\n".join(unknown)
