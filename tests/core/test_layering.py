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
