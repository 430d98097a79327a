#!/usr/bin/env node
// A minimal stand-in for the globals Flamenco Manager gives a job compiler
// script (internal/manager/job_compilers/ in projects.blender.org/studio/flamenco):
// author.Task / author.Command (author.go), print, alert, frameChunker,
// frameCount (js_globals.go), path.join / dirname / basename / stem (js_path.go,
// pkg/crosspath). It runs a job type script in a node `vm` context, as the
// Manager runs it in goja, and prints JSON to stdout.
//
//   node flamenco_standin.js SCRIPT job-type
//       -> {"jobType": JOB_TYPE}
//   node flamenco_standin.js SCRIPT compile '{"name": ..., "settings": {...}}'
//       -> {"tasks": [{"name", "type", "commands": [{"name", "parameters",
//           "totalStepCount"}], "dependencies": [task names]}], "log": [...]}
//   node flamenco_standin.js - chunk FRAMES CHUNK_SIZE
//       -> {"chunks": frameChunker(FRAMES, CHUNK_SIZE)}
//
//   node flamenco_standin.js SCRIPT call FUNCTION '[args...]'
//       -> {"result": FUNCTION(...args)}, for the script's helper functions
//   node flamenco_standin.js serve
//       -> reads one JSON array [SCRIPT, mode, ...args] per line on stdin and
//          writes one JSON answer per line (one node process for many cases).
//
// An exception thrown by the script is printed as {"error": "..."} (with exit
// status 2 outside `serve`), like the Manager refusing the job. Each request
// gets a fresh context, as the Manager makes a fresh VM for each compile.
"use strict";

const fs = require("fs");
const nodePath = require("path");
const vm = require("vm");

// ---- frameChunker / frameCount: a port of js_globals.go ----

function parseGoInt(text) {
    // strconv.ParseInt(strings.TrimSpace(s), 10, 64)
    const t = text.trim();
    if (!/^[+-]?\d+$/.test(t)) {
        throw new Error(`invalid range: "${text}"`);
    }
    return parseInt(t, 10);
}

function frameRangeExplode(frameRange) {
    const frames = new Set();
    const regular = frameRange.split("..").join("-");
    for (const part of regular.split(",")) {
        const startEnd = part.split("-");
        if (startEnd.length === 1) {
            frames.add(parseGoInt(startEnd[0]));
        } else if (startEnd.length === 2) {
            const start = parseGoInt(startEnd[0]);
            const end = parseGoInt(startEnd[1]);
            for (let f = start; f <= end; f++) frames.add(f);
        } else {
            throw new Error(`invalid range "${frameRange}": ${part}`);
        }
    }
    return Array.from(frames).sort((a, b) => a - b);
}

function frameRangeMerge(frames) {
    const ranges = [];
    const appendRange = (from, to) => {
        if (from === to) {
            ranges.push(`${from}`);
        } else if (from + 1 === to) {
            // Two frames are written as "A,B", not "A-B" (as in Flamenco).
            ranges.push(`${from}`, `${to}`);
        } else {
            ranges.push(`${from}-${to}`);
        }
    };
    let start = frames[0];
    let prev = frames[0];
    for (const f of frames) {
        if (f > prev + 1) {
            appendRange(start, prev);
            start = f;
        }
        prev = f;
    }
    appendRange(start, frames[frames.length - 1]);
    return ranges.join(",");
}

function goInt(value) {
    // goja converts a JS number to a Go int by truncation; undefined -> 0.
    const n = Number(value);
    return Number.isFinite(n) ? Math.trunc(n) : 0;
}

function frameChunker(frameRange, chunkSize) {
    const range = `${frameRange}`.trim();
    const size = goInt(chunkSize);
    if (range.length === 0) throw new Error(`invalid range "${range}": empty range`);
    if (size < 1) throw new Error(`invalid chunk size, must be positive number: ${size}`);
    const frames = frameRangeExplode(range);
    if (frames.length === 0) throw new Error(`invalid range "${range}": empty range`);
    const chunks = [];
    for (let i = 0; i < frames.length; i += size) {
        chunks.push(frameRangeMerge(frames.slice(i, i + size)));
    }
    return chunks;
}

function frameCount(frameRange) {
    return frameRangeExplode(`${frameRange}`).length;
}

// ---- path: crosspath.Join / Dir / Base / Stem (Go's `path` + ToSlash) ----

function toSlash(p) {
    return `${p}`.split("\\").join("/");
}

function goClean(p) {
    // Go's path.Clean: like node's posix normalize, but no trailing slash and "" -> ".".
    if (p === "") return ".";
    let cleaned = nodePath.posix.normalize(p);
    if (cleaned.length > 1 && cleaned.endsWith("/")) cleaned = cleaned.slice(0, -1);
    return cleaned;
}

const flamencoPath = {
    join: (...elems) => {
        // Go's path.Join ignores empty elements and returns "" if all are empty.
        const parts = elems.map((e) => `${e}`).filter((e) => e !== "");
        if (parts.length === 0) return "";
        return toSlash(goClean(parts.join("/")));
    },
    dirname: (p) => {
        if (p === "") return ".";
        const slashed = toSlash(p);
        const dir = slashed.slice(0, slashed.lastIndexOf("/") + 1);
        if (dir === "") return ".";
        return dir.length > 1 ? dir.slice(0, -1) : dir;
    },
    basename: (p) => {
        const slashed = toSlash(p);
        if (slashed === "") return ".";
        const trimmed = slashed.replace(/\/+$/, "");
        if (trimmed === "") return "/";
        return trimmed.slice(trimmed.lastIndexOf("/") + 1);
    },
    stem: (p) => {
        const base = flamencoPath.basename(p);
        const ext = nodePath.posix.extname(base);
        return base.slice(0, base.length - ext.length);
    },
};

// ---- author: records tasks and commands (author.go) ----

function makeAuthor() {
    return {
        Task(name, taskType) {
            name = `${name === undefined ? "" : name}`.trim();
            taskType = `${taskType === undefined ? "" : taskType}`.trim();
            if (name === "") throw new Error("author.Task(name, type): name is required");
            if (taskType === "") throw new Error("author.Task(name, type): type is required");
            const task = {
                name, type: taskType, priority: 50, commands: [], dependencies: [],
                addCommand(cmd) { this.commands.push(cmd); },
                addDependency(dep) { this.dependencies.push(dep); },
            };
            return task;
        },
        Command(cmdName, parameters, totalStepCount) {
            return { name: cmdName, parameters, totalStepCount: goInt(totalStepCount) };
        },
    };
}

function runScript(scriptPath, log) {
    const source = fs.readFileSync(scriptPath, "utf8");
    const fmt = (args) => args.map((a) => (typeof a === "string" ? a : JSON.stringify(a))).join(" ");
    const context = vm.createContext({
        author: makeAuthor(),
        path: flamencoPath,
        print: (...args) => log.push(fmt(args)),
        alert: (...args) => log.push("ALERT: " + fmt(args)),
        frameChunker,
        frameCount,
        formatTimestampLocal: (t) => `${t}`,
        shellSplit: (s) => `${s}`.split(/\s+/).filter(Boolean),
    });
    vm.runInContext(source, context, { filename: nodePath.basename(scriptPath) });
    return context;
}

function taskJSON(task) {
    return {
        name: task.name,
        type: task.type,
        commands: task.commands.map((c) => ({
            name: c.name, parameters: c.parameters, totalStepCount: c.totalStepCount,
        })),
        dependencies: task.dependencies.map((d) => d.name),
    };
}

function main(argv) {
    const [scriptPath, mode, ...rest] = argv;
    const log = [];
    try {
        if (argv.length > 0 && argv[0] === "serve") {
            throw new Error("serve takes no further arguments");
        }
        if (mode === "chunk") {
            return { chunks: frameChunker(rest[0], Number(rest[1])) };
        }
        const context = runScript(scriptPath, log);
        if (mode === "job-type") {
            // A top-level `const` is not a property of the global object, but
            // later scripts in the same context see it (goja: runtime.Get).
            return { jobType: vm.runInContext("JOB_TYPE", context) };
        }
        if (mode === "call") {
            const fn = vm.runInContext(rest[0], context);
            return { result: fn(...JSON.parse(rest[1])), log };
        }
        if (mode === "compile") {
            const submitted = JSON.parse(rest[0]);
            const tasks = [];
            const job = {
                name: submitted.name || "test job",
                type: submitted.type || "sdf-preview-render",
                priority: 50,
                created: new Date(0),
                settings: submitted.settings || {},
                metadata: submitted.metadata || {},
                addTask(task) { tasks.push(task); },
            };
            const compileJob = vm.runInContext("compileJob", context);
            compileJob(job);
            return { tasks: tasks.map(taskJSON), settings: job.settings, log };
        }
        throw new Error(`unknown mode ${mode}`);
    } catch (err) {
        return { error: `${err && err.message !== undefined ? err.message : err}`, log };
    }
}

if (process.argv[2] === "serve") {
    const rl = require("readline").createInterface({ input: process.stdin, terminal: false });
    rl.on("line", (line) => {
        let answer;
        try {
            answer = main(JSON.parse(line));
        } catch (err) {
            answer = { error: `bad request: ${err.message}` };
        }
        process.stdout.write(JSON.stringify(answer) + "\n");
    });
} else {
    const answer = main(process.argv.slice(2));
    if ("error" in answer) process.exitCode = 2;
    process.stdout.write(JSON.stringify(answer) + "\n");
}
