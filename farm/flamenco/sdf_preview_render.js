// SPDX-License-Identifier: GPL-3.0-or-later
//
// Flamenco job type "SDF Preview Render" for the Fast SDF Preview extension.
//
// Where to put it
//   Copy this file into the `scripts/` folder next to the `flamenco-manager`
//   executable (create the folder if needed). Flamenco names the job type
//   after the file: `sdf_preview_render.js` -> job type `sdf-preview-render`.
//   The Manager looks for the `scripts/` folder only when it starts (so
//   restart it after creating the folder), then reads the scripts in it again
//   each time it lists job types or compiles a job (edits need no restart).
//   In Blender, press the refresh button next to the job type in the Flamenco
//   panel to fetch the new type.
//
// Worker setup
//   The SDF preview is not a Blender render engine, so Blender's own
//   `--render-frame` / `-a` are never used. Each task starts Blender in the
//   background on the submitted .blend and calls the extension's operator
//   `bpy.ops.sdf.render_frames(...)`, which renders and writes the frames
//   itself. Every worker therefore needs the extension installed and enabled
//   for the user that runs flamenco-worker:
//
//     blender --command extension install-file -r user_default -e \
//         fast_sdf_preview-<version>-linux_x64.zip
//
//   Keep `--factory-startup` out of the Manager's `blenderArgs` variable
//   (default "-b -y"), or the extension is not loaded.
//
// What it writes
//   OUTPUT_DIR/frame_####.exr, one OpenEXR file per frame, named with
//   Blender's `#` convention (frame number zero-padded to 4 digits, e.g.
//   frame_0007.exr). With "overwrite" off, frames that already exist are left
//   alone, so a re-queued task only renders what is missing.
//
// One task per chunk of frames (Flamenco's frameChunker, as in the built-in
// simple_blender_render.js), type "blender", with one `blender-render` command:
//
//   {blender} {blenderArgs} <blendfile> --python-exit-code 1
//       --python-expr "import bpy, sys; bpy.ops.sdf.render_frames(filepath=sys.argv[-1], frames='1-2', ...)"
//       -- OUTPUT_DIR/frame_####.exr
//
// Why the output path is the last argument and not a literal in the Python
// expression: Flamenco rewrites paths in command arguments. A setting under a
// two-way variable's path becomes "{var}/..." at submission, and on the worker
// every argument that contains such a variable is expanded and then has all of
// its slashes converted for the worker's platform (crosspath.ToPlatform). A path
// inside a Python string literal would go through that too: on a Windows worker
// 'S:/out/frame_####.exr' would become 'S:\out\frame_####.exr', whose `\o`
// and `\f` are Python escapes. As its own argument after `--` (Blender ignores
// everything after `--`, and Python sees it in sys.argv) the path is a plain
// path that Flamenco may rewrite freely. The remaining values in the
// expression (frame ranges, method, spp, overwrite) are validated below and
// written as Python literals with pyLiteral().
//
// `--python-exit-code 1` makes Blender exit with status 1 when the expression
// raises (an operator that reports an ERROR raises RuntimeError), so Flamenco
// marks the task failed instead of done.

const METHODS = ["sphere", "enhanced", "relaxed", "ipr", "skipping"];
const SPP_CHOICES = ["1", "4", "16"];

const JOB_TYPE = {
    label: "SDF Preview Render",
    description: "Render frames with the Fast SDF Preview extension (OpenEXR, one file per frame)",
    settings: [
        // Settings for artists to determine:
        { key: "frames", type: "string", required: true,
          eval: "f'{C.scene.frame_start}-{C.scene.frame_end}'",
          evalInfo: {
            showLinkButton: true,
            description: "Scene frame range",
          },
          description: "Frame range to render. Examples: '47', '1-30', '3, 5-10, 47-327'" },
        { key: "chunk_size", type: "int32", default: 10, propargs: {min: 1},
          description: "Number of frames to render in one Blender task" },
        { key: "method", type: "string", required: true, choices: METHODS, default: "skipping",
          description: "Sphere tracing method" },
        // Flamenco only supports choices on string settings (the Blender add-on
        // ignores them on int32), so spp is a string choice, turned into an int
        // in compileJob().
        { key: "spp", type: "string", required: true, choices: SPP_CHOICES, default: "1",
          label: "Samples per Pixel",
          description: "Samples per pixel: 1, 4 or 16" },
        { key: "output_dir", type: "string", subtype: "dir_path", required: true,
          description: "Directory for the frames; files are named frame_####.exr" },
        { key: "overwrite", type: "bool", default: false,
          description: "Render frames whose file already exists again, instead of skipping them" },

        // Automatically filled in by the Flamenco Blender add-on:
        { key: "blendfile", type: "string", required: true, visible: "web",
          description: "Path of the Blend file to render" },
    ]
};

// Name of each frame's file inside output_dir, in Blender's `#` notation.
const FRAME_FILE_PATTERN = "frame_####.exr";

function compileJob(job) {
    print("SDF Preview Render job submitted:", job.name);

    const settings = job.settings;
    const method = checkMethod(settings.method);
    const spp = checkSpp(settings.spp);
    const overwrite = checkOverwrite(settings.overwrite);
    if (!settings.output_dir) {
        throw "SDF Preview Render: the output_dir setting is empty";
    }
    if (!settings.blendfile) {
        throw "SDF Preview Render: the blendfile setting is empty";
    }
    const outputPattern = path.join(settings.output_dir, FRAME_FILE_PATTERN);

    const chunks = frameChunker(settings.frames, settings.chunk_size);
    for (const chunk of chunks) {
        const call = "bpy.ops.sdf.render_frames(" +
            "filepath=sys.argv[-1], " +
            "frames=" + pyLiteral(contiguousRanges(chunk).join(",")) + ", " +
            "method=" + pyLiteral(method) + ", " +
            "spp=" + spp + ", " +
            "overwrite=" + (overwrite ? "True" : "False") + ")";
        const expr = "import bpy, sys; " + call;

        const task = author.Task(`render-${chunk}`, "blender");
        const command = author.Command("blender-render", {
            exe: "{blender}",
            exeArgs: "{blenderArgs}",
            argsBefore: [],
            blendfile: settings.blendfile,
            args: [
                "--python-exit-code", "1",
                "--python-expr", expr,
                "--", outputPattern,
            ],
        }, frameCount(chunk));
        task.addCommand(command);
        job.addTask(task);
    }
}

// frameChunker() gives chunks in Flamenco's "regular" notation: comma-separated
// parts, each a frame "N" or a range "A-B", sorted and without duplicates.
// Two consecutive frames come out as "1,2", not "1-2" (frameRangeMerge in
// js_globals.go), and a chunk can span gaps: "9,10,20,21". The operator reads
// START-END[:STEP] ranges and frames separated by commas, so the chunk goes to
// it as its runs of consecutive frames: "9,10,20,21" -> "9-10,20-21" (one call,
// one summary, the scene's frame put back once).
function contiguousRanges(chunk) {
    const frames = [];
    for (const part of `${chunk}`.split(",")) {
        const m = /^\s*(\d+)\s*(?:-\s*(\d+)\s*)?$/.exec(part);
        if (!m) {
            throw `SDF Preview Render: unexpected frame chunk "${chunk}"`;
        }
        const start = parseInt(m[1], 10);
        const end = m[2] === undefined ? start : parseInt(m[2], 10);
        for (let f = start; f <= end; f++) {
            frames.push(f);
        }
    }

    const ranges = [];
    let runStart = frames[0];
    for (let i = 1; i <= frames.length; i++) {
        if (i < frames.length && frames[i] === frames[i - 1] + 1) {
            continue;
        }
        const runEnd = frames[i - 1];
        ranges.push(runStart === runEnd ? `${runStart}` : `${runStart}-${runEnd}`);
        runStart = frames[i];
    }
    return ranges;
}

// A Python string literal for `value`. JSON's string syntax is a subset of
// Python's: JSON.stringify() gives a double-quoted string in which `"` and `\`
// are backslash-escaped and control characters become \n, \t or \uXXXX, all of
// which Python reads the same way. Only values checked against a fixed set are
// passed here, but the quoting stays correct whatever they contain.
function pyLiteral(value) {
    return JSON.stringify(`${value}`);
}

function checkMethod(method) {
    if (METHODS.indexOf(method) < 0) {
        throw `SDF Preview Render: unknown method "${method}", expected one of ${METHODS.join(", ")}`;
    }
    return method;
}

function checkSpp(spp) {
    const text = `${spp}`;
    if (SPP_CHOICES.indexOf(text) < 0) {
        throw `SDF Preview Render: spp must be one of ${SPP_CHOICES.join(", ")}, not "${text}"`;
    }
    return parseInt(text, 10);
}

function checkOverwrite(overwrite) {
    if (overwrite === undefined || overwrite === null) {
        return false;
    }
    if (typeof overwrite !== "boolean") {
        throw `SDF Preview Render: overwrite must be true or false, not "${overwrite}"`;
    }
    return overwrite;
}
