"""Errors a user can act on: one line that says what is wrong, where, and how to fix it."""
from __future__ import annotations


class SDFError(Exception):
    """Base class: the message is shown as is (command line: stderr + exit 2; Blender: report)."""


class PresetError(SDFError):
    """A preset file or scene description is malformed, incomplete or out of range."""


class SceneError(PresetError):
    """An object of a well-formed scene cannot be traced as it is (found when the scene is flattened:
    the command line names the scene's file in front of it)."""


class RenderError(SDFError):
    """The renderer cannot run: no GL context, a shader that fails to compile, a bad setting."""


class ShaderCompileError(RenderError):
    """A GLSL program failed to compile; the message names shaders/FILE.glsl:LINE."""

    def __init__(self, message: str, locations: list[str] | None = None):
        super().__init__(message)
        self.locations = locations or []


class OutputError(SDFError):
    """An output file cannot be written (the existing file, if any, is left unchanged)."""
