"""The viewer's own exceptions; `rig.cli` maps them to exit codes and one line on stderr."""


class ViewerInputError(ValueError):
    """A rendering argument or output path that cannot be used (size, frame rate, file): exit 2."""


class ViewerFailure(RuntimeError):
    """Rendering could not be done although the input was fine (no GL context, no window): exit 1."""
