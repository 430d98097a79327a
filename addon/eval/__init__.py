"""What the extension ships of the evaluation: the metrics and the converged reference (the
export's comparison). No bpy. The benchmark and the measurements are addon/studies."""
