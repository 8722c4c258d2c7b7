"""The `ixi-studio` command: one module a command group (docs in each command's --help)."""

from studio.cli.main import cli, main

__all__ = ["cli", "main"]
