"""moderngl passes and the renderer. No bpy."""
