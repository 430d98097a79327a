"""The layering rule of DESIGN.md: core, gpu and eval never import Blender; the studies sit above
what ships, and nothing that ships imports them."""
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


def test_core_gpu_eval_and_the_studies_never_import_blender():
    offenders = []
    files = [f for pkg in ("core", "gpu", "eval", "studies") for f in (ROOT / pkg).rglob("*.py")]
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


# the order of DESIGN.md: a package imports only those before it. commands (the shipped commands of
# the command line) and studies (the benchmark and the measurements) sit above what the extension is
ORDER = ("core", "gpu", "eval", "blender", "commands", "studies")
PACKAGES = {p.name for p in ROOT.iterdir() if (p / "__init__.py").is_file()}


def _allowed(f: Path) -> set[str]:
    """What a module of the add-on may import: the packages below its own; a study itself (not its
    command, studies/commands/) only core, gpu and eval, as the studies' modules measure what ships
    and need neither Blender nor the command line."""
    pkg = f.relative_to(ROOT).parts[0]
    if pkg == "studies" and f.relative_to(ROOT).parts[1] != "commands":
        return {"core", "gpu", "eval", "studies"}
    return set(ORDER[:ORDER.index(pkg) + 1])


def test_the_packages_import_only_those_below_them():
    """core imports no other package, gpu only core, eval core and gpu; blender may use them all;
    the commands sit above them, the studies above everything: nothing that ships imports a study
    (and the registry, addon/__main__.py, lists both)."""
    assert PACKAGES == set(ORDER), "a new package of the add-on needs its place in ORDER"
    offenders = []
    for pkg in ORDER:
        for f in (ROOT / pkg).rglob("*.py"):
            allowed = _allowed(f)
            for line, target in _addon_imports(f):
                if target in ORDER and target not in allowed:
                    offenders.append(f"{f.relative_to(ROOT.parent)}:{line}: {pkg} imports {target}")
    assert not offenders, "\n".join(offenders)


def test_nothing_the_extension_ships_imports_the_studies_blender_side():
    """addon/blender/studies (what a measurement needs of bpy itself) is left out of the extension
    as one folder: no other module of addon/blender imports it."""
    offenders = []
    for f in (ROOT / "blender").glob("*.py"):
        for node in ast.walk(ast.parse(f.read_text())):
            if isinstance(node, ast.ImportFrom) and node.level == 1 and (
                    (node.module or "").split(".")[0] == "studies" or any(a.name == "studies" for a in node.names)):
                offenders.append(f"{f.relative_to(ROOT.parent)}:{node.lineno}")
    assert not offenders, offenders
    assert (ROOT / "blender" / "studies" / "latency.py").is_file()


# ---- the Blender wing: one job per room (issue 27, item 4) -------------------------------------

def _blender_imports():
    """{module: {(sibling module, name or None)}} for every import between addon/blender's modules,
    those inside functions too."""
    out = {}
    for f in (ROOT / "blender").glob("*.py"):
        edges = set()
        for node in ast.walk(ast.parse(f.read_text())):
            if isinstance(node, ast.ImportFrom) and node.level == 1:
                if node.module:
                    edges |= {(node.module.split(".")[0], a.name) for a in node.names}
                else:
                    edges |= {(a.name, None) for a in node.names}
        out[f.stem] = edges
    return out


#: the one circle left (through imports inside functions): the viewports share the live preview's GL
#: worker (preview.live), and the preview turns the viewports' drawing on and off
KNOWN_CIRCLE = {"prefs", "preview", "viewport"}


def test_the_blender_wing_has_no_import_circle_but_the_one_named():
    graph = {m: {t for t, _ in edges if t != m} for m, edges in _blender_imports().items()}

    def reach(start):
        seen, todo = set(), [start]
        while todo:
            for t in graph.get(todo.pop(), ()):
                if t not in seen:
                    seen.add(t)
                    todo.append(t)
        return seen
    circular = {m for m in graph if m in reach(m)}
    assert circular <= KNOWN_CIRCLE, sorted(circular - KNOWN_CIRCLE)
    assert not {"animation", "extract", "build"} & circular


def test_no_blender_module_takes_another_ones_private_names():
    taken = [f"{m} imports {t}.{name}" for m, edges in _blender_imports().items() for t, name in edges
             if name is not None and name.startswith("_") and t != m]
    assert not taken, taken


def test_the_scene_model_is_made_in_one_room():
    """Only extract.py (read_scene and the live preview's SceneReader) builds a Scene from Blender (the
    studies' own pictures, blender/studies, make theirs from scratch)."""
    makers = sorted(f.stem for f in (ROOT / "blender").glob("*.py")
                    if any(isinstance(n, ast.Call) and isinstance(n.func, ast.Name) and n.func.id == "Scene"
                           for n in ast.walk(ast.parse(f.read_text()))))
    assert makers == ["extract"], makers
