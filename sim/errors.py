"""The simulation's own exception for input it cannot use (a scene or ball file, a value).

`rig.cli` maps it to exit code 2 with its message as the one line on stderr; the message starts
with where the problem is (`file:line: ...`, or the argument's name).
"""


class SimInputError(ValueError):
    """Input the simulation cannot use; the message names the file and line, or the value."""
