"""Moving an empty or changing a value never compiles; a change of structure compiles once."""
from dataclasses import replace

from addon.core.scene import Light, RenderSettings, Scene, Transform, make_node
from addon.gpu.renderer import program_compiles
from addon.gpu.settings import ground_truth

SIZE = (24, 16)


def _scene(radius=0.5, x=0.0, extra=()):
    return Scene(objects=(make_node("S", "sphere", {"radius": radius}, location=(x, 0, 0)),
                          make_node("B", "box", location=(1, 1, 0)), *extra),
                 lights=(Light(type="SUN"),), render=RenderSettings(resolution=SIZE))


def test_values_and_transforms_do_not_compile(renderer):
    renderer.render(_scene(), ground_truth())
    before = program_compiles()
    for i in range(5):
        renderer.render(_scene(radius=0.3 + 0.1 * i, x=0.2 * i), ground_truth())
    moved = _scene()
    moved = replace(moved, objects=(replace(moved.objects[0], transform=Transform(location=(2.0, 1.0, 0.5),
                                                                                 scale=(1.0, 2.0, 0.5))),
                                    moved.objects[1]))
    frame = renderer.render(moved, ground_truth())
    assert program_compiles() == before
    assert frame.stats["compiles_this_frame"] == 0


def test_structure_change_compiles_once_and_back_hits_the_cache(renderer):
    renderer.render(_scene(), ground_truth())
    before = program_compiles()
    bigger = _scene(extra=(make_node("T", "torus"),))
    renderer.render(bigger, ground_truth())
    renderer.render(bigger, ground_truth())
    assert program_compiles() == before + 1
    renderer.render(_scene(), ground_truth())
    assert program_compiles() == before + 1
