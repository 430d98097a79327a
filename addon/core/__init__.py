"""Pure Python + numpy: scene model, catalog, presets, code generation. No bpy, no GL."""
