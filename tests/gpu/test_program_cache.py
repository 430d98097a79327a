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


def _transformed(scene, **transform):
    # (a name no other test gives a node: the renderer remembers the nodes it has seen rotated)
    return replace(scene, objects=(replace(scene.objects[0], name="Spun", transform=Transform(**transform)),
                                   *scene.objects[1:]))


def test_values_and_transforms_do_not_compile(renderer):
    renderer.render(_scene(), ground_truth())
    before = program_compiles()
    for i in range(5):
        renderer.render(_scene(radius=0.3 + 0.1 * i, x=0.2 * i), ground_truth())
    assert program_compiles() == before
    # the first rotation or scale of a node that only moved reads its full frame: one compile, and
    # none again for that node, whatever it does next (back to no rotation included)
    renderer.render(_transformed(_scene(), location=(0.3, 0.0, 0.0)), ground_truth())
    frame = renderer.render(_transformed(_scene(), location=(2.0, 1.0, 0.5), scale=(1.0, 2.0, 0.5)), ground_truth())
    assert frame.stats.compiles_this_frame == 1
    before = program_compiles()
    for transform in (dict(location=(1.0, 0.0, 0.0), rotation_euler=(0.3, 0.2, 0.1)), dict(scale=(2.0, 2.0, 2.0)),
                      dict(location=(0.5, 0.5, 0.0))):
        frame = renderer.render(_transformed(_scene(), **transform), ground_truth())
        assert frame.stats.compiles_this_frame == 0
    assert program_compiles() == before


def test_structure_change_compiles_once_and_back_hits_the_cache(renderer):
    renderer.render(_scene(), ground_truth())
    before = program_compiles()
    bigger = _scene(extra=(make_node("T", "torus"),))
    renderer.render(bigger, ground_truth())
    renderer.render(bigger, ground_truth())
    assert program_compiles() == before + 1
    renderer.render(_scene(), ground_truth())
    assert program_compiles() == before + 1
