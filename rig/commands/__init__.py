"""CLI subcommands, one module each (see `rig.cli`)."""
