"""Fast SDF Preview extension entry: Blender imports this package; everything lives in addon/."""
from .addon import register, unregister

__all__ = ["register", "unregister"]
