"""Metrics, benchmark and stress suite. No bpy."""
