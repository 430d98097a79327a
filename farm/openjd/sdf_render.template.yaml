# Fast SDF Preview: render a frame range on a farm that runs Open Job Description (AWS Deadline
# Cloud, or `openjd run` on one machine). One task per chunk of frames; each task runs the
# headless command
#     PYTHON -m addon render --preset SCENE --frames CHUNK --method METHOD --spp SAMPLES
#            --out OUTPUTDIR/frame_####.exr --overwrite=OVERWRITE
# which builds the preset in headless Blender (the bpy module) or opens the .blend, evaluates the
# animation at every frame and writes OUTPUTDIR/frame_0001.exr (R G B A Z steps) with
# frame_0001.json (the frame's stats) beside it. A frame whose image exists is skipped unless
# Overwrite is true, so a task that is retried renders only the frames it did not finish.
#
# The task starts through a small launcher (embedded below, run by Launcher, the worker's `python3`) that
# finds the add-on and its Python: AddonPath is the folder that holds `addon/` (by default this
# template's own checkout: the template folder and the two above it are searched), Python the
# interpreter with the add-on's requirements (by default AddonPath/.venv, as `make venv` makes
# it, else the launcher's own). A Scene that is not a file but names a bundled preset
# (`primitives`) is that preset.
#
#   openjd check farm/openjd/sdf_render.template.yaml
#   openjd run farm/openjd/sdf_render.template.yaml -p Scene=presets/primitives.json \
#       -p Frames=1-6 -p ChunkSize=2 -p Method=skipping -p OutputDir=out/frames
specificationVersion: jobtemplate-2023-09
extensions:
  - TASK_CHUNKING
name: "SDF render: {{RawParam.Scene}} frames {{Param.Frames}}"
description: Fast SDF Preview renders a frame range of a preset or .blend, one EXR per frame.
parameterDefinitions:
  - name: Scene
    type: PATH
    objectType: FILE
    dataFlow: IN
    description: A preset file or a .blend file (or the name of a bundled preset, e.g. primitives).
  - name: Frames
    type: STRING
    description: The frames, START-END[:STEP], or several separated by commas.
    default: "1-6"
    minLength: 1
  - name: ChunkSize
    type: INT
    description: Frames per task (each task first pays the start of Python, bpy and the scene; docs/frames.md).
    default: 10
    minValue: 1
  - name: Method
    type: STRING
    description: The sphere tracer.
    default: skipping
    allowedValues: [sphere, enhanced, relaxed, ipr, skipping]
  - name: Samples
    type: INT
    description: Samples per pixel.
    default: 1
    allowedValues: [1, 4, 16]
  - name: Overwrite
    type: STRING
    description: Render frames whose image exists again (false skips them).
    default: "false"
    allowedValues: ["false", "true"]
  - name: EnableAutoexec
    type: STRING
    description: Trust a .blend's Python (drivers' expressions run unrestricted), as Blender's -y does.
    default: "false"
    allowedValues: ["false", "true"]
  - name: OutputDir
    type: PATH
    objectType: DIRECTORY
    dataFlow: OUT
    description: Where frame_####.exr and frame_####.json go (made if missing).
  - name: Python
    type: STRING
    description: The Python that has the add-on's requirements (bpy, moderngl, OpenImageIO); empty for AddonPath/.venv.
    default: ""
  - name: Launcher
    type: STRING
    description: The interpreter that runs the small launcher below (any Python 3; `python` or `py` on Windows).
    default: python3
    minLength: 1
  - name: AddonPath
    type: PATH
    objectType: DIRECTORY
    dataFlow: NONE
    description: The folder that holds the add-on's `addon` package (default this template's checkout).
    default: "."
steps:
  - name: Render
    parameterSpace:
      taskParameterDefinitions:
        - name: Frame
          type: CHUNK[INT]
          range: "{{Param.Frames}}"
          chunks:
            defaultTaskCount: "{{Param.ChunkSize}}"
            rangeConstraint: NONCONTIGUOUS
    script:
      embeddedFiles:
        - name: Launch
          type: TEXT
          filename: sdf_launch.py
          data: |
            # Finds the add-on and its Python, then runs `python -m addon render ARGS`.
            import os, subprocess, sys
            from pathlib import Path
            where, python, scene, args = Path(sys.argv[1]).resolve(), sys.argv[2], sys.argv[3], sys.argv[4:]
            root = next((d for d in [where, *list(where.parents)[:2]] if (d / "addon" / "__main__.py").is_file()), None)
            if root is None:
                sys.exit(f"AddonPath {where}: no addon/ package in it or two folders up; give the folder that holds addon/")
            if not python:
                venv = [root / ".venv" / "bin" / "python", root / ".venv" / "Scripts" / "python.exe"]
                python = next((str(p) for p in venv if p.is_file()), sys.executable)
            if not Path(scene).exists() and (root / "presets" / (Path(scene).name + ".json")).is_file():
                scene = Path(scene).name
            path = os.pathsep.join([str(root)] + [p for p in [os.environ.get("PYTHONPATH", "")] if p])
            sys.stdout.flush()
            sys.exit(subprocess.call([python, "-m", "addon", "render", "--preset", scene, *args],
                                     env=dict(os.environ, PYTHONPATH=path)))
      actions:
        onRun:
          command: "{{Param.Launcher}}"
          args:
            - "{{Task.File.Launch}}"
            - "{{Param.AddonPath}}"
            - "{{Param.Python}}"
            - "{{Param.Scene}}"
            - "--frames={{Task.Param.Frame}}"
            - "--method"
            - "{{Param.Method}}"
            - "--spp"
            - "{{Param.Samples}}"
            - "--out"
            - "{{Param.OutputDir}}/frame_####.exr"
            - "--overwrite={{Param.Overwrite}}"
            - "--enable-autoexec={{Param.EnableAutoexec}}"
