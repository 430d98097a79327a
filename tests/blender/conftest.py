import pytest


@pytest.fixture(scope="session")
def bpy_mod():
    bpy = pytest.importorskip("bpy")
    from addon.blender import register
    register()
    return bpy


@pytest.fixture
def fresh(bpy_mod):
    from addon.blender.headless import fresh_scene
    return fresh_scene()
