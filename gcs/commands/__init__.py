"""Subcommands of the ``gcs`` CLI, one module each, discovered by ``gcs.cli``."""
