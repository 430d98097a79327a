"""python -m addon mesh: bake the field to a coloured mesh or an OpenVDB level set."""
from __future__ import annotations

from .common import UsageError, check_output, require_bpy


def add_parser(sub):
    me = sub.add_parser("mesh", help="bake the field to a coloured mesh (.ply, .obj) or an OpenVDB level set (.vdb)")
    me.add_argument("--preset", required=True, help="preset name (presets/NAME.json) or path to a preset file")
    me.add_argument("--resolution", type=int, default=256, help="voxels across the scene's largest side "
                    "(default 256); a scene with a plane or an endless repetition is baked inside the box "
                    "around its bounded parts")
    me.add_argument("--out", required=True, help="output file: .ply or .obj (vertex colours) or .vdb")
    me.add_argument("--blender", action="store_true",
                    help="load the preset through headless Blender (empties, then extraction), as render does")
    return me


def run(args) -> int:
    """Bake the field: a coloured mesh (.ply, .obj) or an OpenVDB level set (.vdb)."""
    from ..core import meshing
    from ..gpu.sampling import bake_to_file
    out = check_output(args.out, (".ply", ".obj", ".vdb"), "--out")
    try:
        meshing.check_resolution(args.resolution)
    except meshing.BakeError as e:
        raise UsageError(f"--resolution: {e}") from None
    if args.blender:
        require_bpy()
        from ..blender import headless
        scene = headless.load_preset(args.preset)
    else:
        from ..core import preset
        scene = preset.load(args.preset)
    meshing.grid_for(scene, args.resolution)          # an empty or unbounded tree is one line, before the GL work
    bake = bake_to_file(scene, args.resolution, out)
    st = bake.stats
    what = (f"{st['vertices']} vertices, {st['faces']} faces" if bake.mesh is not None
            else f"{st['active_voxels']} active voxels")
    print(f"{scene.name} at {args.resolution} voxels across (voxel {st['voxel']:.4g} m): {what}, "
          f"{st['evaluations']} field evaluations, {st['total_s']:.2f} s ({st['field_s']:.2f} s evaluating)"
          f"{', clipped to the bounded parts' if st['clipped'] else ''} -> {out}")
    return 0
