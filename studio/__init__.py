"""IXI Motion Studio: every side effect (CLI, files, service, editor, robot link)."""
