"""The studies: the benchmark and its report, the stress suite, the gallery, the latency, profile
and driver measurements and the one-page measurements behind docs/*.md. They run from the source
tree (`python -m addon STUDY`: studies/commands/, a module each), never in Blender: the extension
leaves this folder out. They import core, gpu and eval; their commands (studies/commands/) also
the command line's helpers and, to drive headless Blender, blender. Nothing shipped imports them."""
