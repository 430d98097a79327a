import pytest


@pytest.fixture(scope="session")
def bpy_mod():
    bpy = pytest.importorskip("bpy", reason="missing: bpy (make venv installs the wheel)")
    from addon.blender import register, unregister
    register()
    yield bpy
    # a clean end: the bpy module of Blender 4.2 crashes at exit with Python classes still registered
    from addon.blender import preview
    preview.live.worker_factory = None
    unregister()


@pytest.fixture
def fresh(bpy_mod):
    from addon.blender.headless import fresh_scene
    return fresh_scene()
