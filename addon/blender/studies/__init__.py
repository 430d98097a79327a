"""The studies' Blender side (run from the source tree, not in the extension): what a measurement
needs of bpy itself, as the live preview's edit latency and Blender's own Mesh to SDF Grid node.
The studies reach it through their commands (addon/studies/commands); nothing the extension
ships imports it."""
