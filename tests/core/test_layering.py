"""The layering rule of DESIGN.md: core, gpu and eval never import Blender."""
import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2] / "addon"
FORBIDDEN = {"bpy", "bmesh", "mathutils", "bpy_extras", "bl_math", "gpu_extras"}


def _imports(path: Path):
    tree = ast.parse(path.read_text(), filename=str(path))
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for a in node.names:
                yield node.lineno, a.name.split(".")[0]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            yield node.lineno, node.module.split(".")[0]


def test_core_gpu_eval_never_import_blender():
    offenders = []
    files = [f for pkg in ("core", "gpu", "eval") for f in (ROOT / pkg).rglob("*.py")]
    assert len(files) > 10
    for f in files:
        for line, mod in _imports(f):
            if mod in FORBIDDEN:
                offenders.append(f"{f.relative_to(ROOT.parent)}:{line}: imports {mod}")
    assert not offenders, "\n".join(offenders)


def test_core_imports_no_gl():
    for f in (ROOT / "core").rglob("*.py"):
        mods = {m for _, m in _imports(f)}
        assert "moderngl" not in mods and "glcontext" not in mods, f


def test_only_blender_layer_imports_bpy_and_it_does():
    users = {f.relative_to(ROOT).parts[0] for f in ROOT.rglob("*.py") if "bpy" in {m for _, m in _imports(f)}}
    assert users == {"blender"}


def _addon_imports(path: Path):
    """The add-on's packages a module imports (relative imports resolved against its own package)."""
    pkg = path.relative_to(ROOT).parts[:-1]
    tree = ast.parse(path.read_text(), filename=str(path))
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.level > 0:
            base = list(pkg[:len(pkg) - (node.level - 1)]) if node.level - 1 <= len(pkg) else []
            parts = base + (node.module.split(".") if node.module else [])
            if parts:
                yield node.lineno, parts[0]
            else:                                    # `from .. import x`: x is a package of the add-on
                for a in node.names:
                    yield node.lineno, a.name.split(".")[0]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module and node.module.startswith("addon."):
            yield node.lineno, node.module.split(".")[1]


# the order of DESIGN.md: a package imports only those before it
ORDER = ("core", "gpu", "eval", "blender")


def test_the_packages_import_only_those_below_them():
    """core imports no other package, gpu only core, eval core and gpu; blender may use them all
    (and the command line, addon/__main__.py, sits above everything)."""
    offenders = []
    for i, pkg in enumerate(ORDER):
        allowed = set(ORDER[:i + 1])
        for f in (ROOT / pkg).rglob("*.py"):
            for line, target in _addon_imports(f):
                if target in ORDER and target not in allowed:
                    offenders.append(f"{f.relative_to(ROOT.parent)}:{line}: {pkg} imports {target}")
    assert not offenders, "\n".join(offenders)
