"""A scene pays only for what it uses: features it does not use are compiled out, bounding
volumes cut primitive evaluations without changing the image, provable misses are not traced."""
import re
from pathlib import Path

import numpy as np
import pytest

from addon.core import codegen, preset
from addon.core.scene import Light, Material, RenderSettings, Scene, make_node
from addon.gpu import methods
from addon.gpu.renderer import program_compiles
from addon.gpu.settings import ground_truth, method_defaults

BALL = make_node("ball", "sphere", {"radius": 0.5}, location=(0, 0, 0.5))
FLOOR = make_node("floor", "plane")


def main_source(renderer, scene, method="sphere"):
    s = method_defaults(method)
    gen = codegen.generate(scene, bounds=s.bounds)
    main = [p for p in methods.get(method, s).passes if p.name == "main"][0]
    return renderer.program_source(main, s, gen)


def calls(src, name):
    return len(re.findall(rf"\b{name}\s*\(", src))


SHADERS = Path(__file__).resolve().parents[2] / "shaders"


def feature_code(path: str, condition: str) -> str:
    """The code a shader library file holds under `#if CONDITION`, up to the block's first nested
    directive (comments and blank lines dropped): read from the file, so that the test follows the
    shader as it is written rather than a copy of one of its lines."""
    lines = (SHADERS / path).read_text().splitlines()
    start = next(i for i, line in enumerate(lines) if line.strip() == f"#if {condition}")
    block = []
    for line in lines[start + 1:]:
        if line.strip().startswith("#"):
            break
        block.append(line)
    return _code(block)


def _code(lines) -> str:
    kept = (line.split("//")[0].strip() for line in lines)
    return "\n".join(line for line in kept if line)


def holds(src: str, code: str) -> bool:
    assert code, "an empty feature block: the test would hold nothing"
    return code in _code(src.splitlines())


def test_no_shadow_loop_without_shadow_casting_lights(renderer):
    lit = Scene(objects=(BALL, FLOOR), lights=(Light(type="SUN"),))
    dark = Scene(objects=(BALL, FLOOR), lights=(Light(type="SUN", cast_shadows=False),))
    off = lit.with_render(shadows=False)
    assert calls(main_source(renderer, lit), "shadowVisibility") >= 1
    for scene in (dark, off):
        src = main_source(renderer, scene)
        assert calls(src, "shadowVisibility") == 0 and calls(src, "softShadowSkipping") == 0


def test_no_ao_fog_or_checker_code_unless_used(renderer):
    plain = Scene(objects=(BALL, FLOOR), lights=(Light(),))
    src = main_source(renderer, plain)
    fog_code, checker_code = feature_code("lib/shading.glsl", "FOG"), feature_code("lib/common.glsl", "CHECKER")
    assert calls(src, "ambientOcclusion") == 0 and not holds(src, fog_code) and not holds(src, checker_code)
    ao = main_source(renderer, plain.with_render(ambient_occlusion=True))
    fog = main_source(renderer, plain.with_render(fog_density=0.1))
    checkered = Scene(objects=(BALL, make_node("floor", "plane", material=Material(checker_size=1.0))),
                      lights=(Light(),))
    assert calls(ao, "ambientOcclusion") >= 1
    assert holds(fog, fog_code) and not holds(fog, checker_code)
    assert holds(main_source(renderer, checkered), checker_code)


@pytest.mark.parametrize("ltype", ["SPOT", "AREA", "SUN"])
def test_each_light_type_only_when_present(renderer, ltype):
    code = feature_code("lib/lights.glsl", f"HAS_{ltype}")
    others = [t for t in ("SUN", "POINT", "SPOT", "AREA") if t != ltype]
    without = Scene(objects=(BALL,), lights=tuple(Light(type=t) for t in others))
    with_it = Scene(objects=(BALL,), lights=(Light(type=ltype),))
    assert not holds(main_source(renderer, without), code)
    assert holds(main_source(renderer, with_it), code)


def test_positional_light_code_only_with_point_spot_or_area_lights(renderer):
    code = feature_code("lib/lights.glsl", "HAS_POINT || HAS_SPOT || HAS_AREA")    # the inverse-square falloff
    assert not holds(main_source(renderer, Scene(objects=(BALL,), lights=(Light(type="SUN"),))), code)
    for t in ("POINT", "SPOT", "AREA"):
        assert holds(main_source(renderer, Scene(objects=(BALL,), lights=(Light(type=t),))), code)


def test_toggling_a_feature_costs_one_compile_and_back_hits_the_cache(renderer):
    scene = Scene(objects=(BALL, FLOOR), lights=(Light(),), render=RenderSettings(resolution=(16, 12)))
    renderer.render(scene, ground_truth())
    before = program_compiles()
    renderer.render(scene.with_render(ambient_occlusion=True), ground_truth())
    assert program_compiles() == before + 1
    renderer.render(scene, ground_truth())
    renderer.render(scene.with_render(ambient_occlusion=True), ground_truth())
    assert program_compiles() == before + 1


# ---- bounds (the numpy side: tests/core/test_bounds_tree.py) -------------------------------------

@pytest.mark.parametrize("name", ["sponza", "columns"])
def test_bounds_cut_primitive_evaluations_keep_the_image(renderer, name):
    scene = preset.load(name)
    size = (64, 36)
    on = renderer.render(scene, method_defaults("skipping").with_(count_primitives=True, bounds=True), size=size)
    off = renderer.render(scene, method_defaults("skipping").with_(count_primitives=True, bounds=False), size=size)
    from addon.eval.metrics import display, psnr
    assert psnr(display(off.rgba), display(on.rgba)) >= 60
    assert off.stats.primitive_evaluations.per_pixel >= 2 * on.stats.primitive_evaluations.per_pixel
    assert on.stats.steps.total == pytest.approx(off.stats.steps.total, rel=0.02)


def test_sky_pixels_the_prepass_proves_empty_cost_nothing(renderer):
    scene = preset.load("primitives").with_render(shadows=False)
    size = (96, 54)
    f = renderer.render(scene, method_defaults("skipping"), size=size)
    gt = renderer.render(scene, ground_truth(), size=size)
    untraced = f.steps == 0
    assert f.stats.untraced_fraction > 0.1            # the sky above the horizon
    assert not np.any(gt.hit[untraced]), "an untraced pixel must be one that shows nothing"
    assert f.stats.untraced_samples == int(untraced.sum())
    paper = renderer.render(scene, method_defaults("skipping").with_(head_start="paper"), size=size)
    assert paper.stats.untraced_fraction == 0.0       # the paper's head start proves nothing


def test_a_rounded_thin_ellipsoid_renders_the_same_twisted_by_nothing_and_with_bounds(renderer):
    """round(0.3) of a 2 x 0.2 x 0.2 ellipsoid (its field is as little as a fifth of the distance):
    under a twist of negligible rate the warp's clamp once cut a fifth of it away, and with bounds
    on a sphere beside it hid part of it. Both must show the same object as the plain one."""
    from addon.core.scene import Camera
    from addon.eval.metrics import compare_frames
    ell = make_node("e", "ellipsoid", {"size": (2.0, 0.2, 0.2)})
    rounded = make_node("r", "round", {"radius": 0.3}, children=[ell], location=(0, 0, 1))
    twisted = make_node("t", "twist", {"rate": 1e-4}, location=(0, 0, 1),
                        children=[make_node("r", "round", {"radius": 0.3}, children=[ell])])
    ball = make_node("b", "sphere", {"radius": 0.3}, location=(1.6, 0.2, 1.4))
    cam = Camera(location=(0, -5, 1.2), rotation_euler=(1.53, 0, 0), lens=40)
    size = (96, 54)

    def render(obj, bounds=False):
        scene = Scene(objects=(obj, ball, FLOOR), lights=(Light(type="SUN"),), camera=cam)
        return renderer.render(scene, ground_truth().with_(bounds=bounds), size=size)
    plain = render(rounded)
    assert plain.hit.mean() > 0.3
    for other in (render(twisted), render(rounded, bounds=True), render(twisted, bounds=True)):
        m = compare_frames(plain, other)
        assert m["missed_pixels"] == 0 and m["psnr"] >= 40, m
        assert np.array_equal(plain.hit, other.hit)


def test_loops_of_several_kinds_under_one_parent_compile_and_match_the_reference(renderer):
    """Two or more same-kind runs under one union (here 1,200 spheres, boxes and tori, and a plain
    run of 20 of each) each get their own loop counters: they compile, and the field is the
    reference evaluator's."""
    import dataclasses

    from addon.core import codegen
    from addon.core.scene import make_node
    from addon.studies.latency import grid_scene
    big = grid_scene(1200)
    kinds = [("sphere", {"radius": 0.2}), ("box", {}), ("torus", {})]
    small_kids = [make_node(f"S{i}", kinds[i % 3][0], kinds[i % 3][1], location=(i * 0.3 - 9, 1.0, 0.3))
                  for i in range(60)]
    small = dataclasses.replace(big, objects=(make_node("Row", "union", {}, children=small_kids),))
    import numpy as np

    from addon.core import reference
    for scene in (big, small):
        gen = codegen.generate(scene)
        # a loop per kind: spheres, boxes, tori (and in the big grid, whose spheres turn, the
        # ellipsoids a rotated sphere is traced as: flatten._absorb_scale)
        kinds_of = {g.members[0].spec.name for g in gen.flat.groups.values()}
        assert len(gen.flat.groups) == len(kinds_of) >= 3
        pts = np.random.default_rng(3).uniform((-10, -3, -1), (10, 18, 2), (2000, 3))
        gl = renderer.evaluate(scene, pts).astype(np.float64)
        ref = reference.evaluate(scene, pts.astype(np.float32).astype(np.float64))
        assert np.abs(gl - ref).max() <= 2e-4 * max(1.0, np.abs(ref).max())
        frame = renderer.render(scene.with_render(shadows=False), size=(48, 27))
        assert frame.stats.nan_pixels == 0 and frame.stats.steps_per_pixel > 1
