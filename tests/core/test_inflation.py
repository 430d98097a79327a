"""The paper's SDF scaling, decided per node without a GL context: which nodes the pre-pass
inflates and which it deflates (the renders: tests/gpu/test_skipping.py)."""
import pytest

from addon.core.scene import Camera, Scene, make_node
from addon.gpu import methods
from addon.gpu.settings import method_defaults


def test_inflation_follows_the_paper():
    """Inflate; deflate where the camera is inside; the other way round for subtracted shapes."""
    cam = Camera(location=(0, 0, 0))
    a = make_node("outside", "sphere", {"radius": 1.0}, location=(5, 0, 0))
    b = make_node("around", "sphere", {"radius": 3.0})
    c = make_node("cut", "subtraction", children=[
        make_node("base", "box", {"size": (20, 20, 20)}),
        make_node("hole_far", "sphere", {"radius": 1.0}, location=(0, 5, 0)),
        make_node("hole_here", "sphere", {"radius": 1.0})])
    scene = Scene(camera=cam, objects=(a, b, c))
    from addon.core import codegen
    gen = codegen.generate(scene)
    s = method_defaults("skipping").with_(head_start="paper", scale_factor=1.1)
    inf = methods.inflation(scene, gen, s)
    by_name = {fn.node.name: inf[fn.index] for fn in gen.flat.nodes if fn.index in inf}
    assert by_name == pytest.approx({"outside": 1.1, "around": 1 / 1.1, "base": 1 / 1.1,
                                     "hole_far": 1 / 1.1, "hole_here": 1.1})
    assert methods.inflation(scene, gen, s.with_(scaling=False)) == {}
