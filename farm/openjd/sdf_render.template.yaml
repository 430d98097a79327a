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
# Workers need a Python with the add-on's requirements (`make venv` makes one) and the add-on's
# folder (the one that holds `addon/`): give them as Python and AddonPath.
#
#   openjd check farm/openjd/sdf_render.template.yaml
#   openjd run farm/openjd/sdf_render.template.yaml -p Scene=presets/primitives.json \
#       -p Frames=1-6 -p ChunkSize=2 -p OutputDir=$PWD/out/frames \
#       -p Python=$PWD/.venv/bin/python -p AddonPath=$PWD
specificationVersion: jobtemplate-2023-09
extensions:
  - TASK_CHUNKING
name: "SDF render: {{Param.Scene}} frames {{Param.Frames}}"
description: Fast SDF Preview renders a frame range of a preset or .blend, one EXR per frame.
parameterDefinitions:
  - name: Scene
    type: STRING
    description: A preset name (presets/NAME.json), a preset file or a .blend file.
    minLength: 1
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
  - name: OutputDir
    type: PATH
    objectType: DIRECTORY
    dataFlow: OUT
    description: Where frame_####.exr and frame_####.json go (made if missing).
  - name: Python
    type: STRING
    description: The Python that has the add-on's requirements (bpy, moderngl, OpenImageIO).
    default: python3
    minLength: 1
  - name: AddonPath
    type: PATH
    objectType: DIRECTORY
    dataFlow: IN
    description: The folder that holds the add-on's `addon` package (this repository).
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
    stepEnvironments:
      - name: AddonOnPythonPath
        variables:
          PYTHONPATH: "{{Param.AddonPath}}"
    script:
      actions:
        onRun:
          command: "{{Param.Python}}"
          args:
            - "-m"
            - "addon"
            - "render"
            - "--preset"
            - "{{Param.Scene}}"
            - "--frames"
            - "{{Task.Param.Frame}}"
            - "--method"
            - "{{Param.Method}}"
            - "--spp"
            - "{{Param.Samples}}"
            - "--out"
            - "{{Param.OutputDir}}/frame_####.exr"
            - "--overwrite={{Param.Overwrite}}"
