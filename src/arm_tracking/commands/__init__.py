"""Sub-commands of the ``arm-tracking`` CLI, one module each.

Each module defines ``add_arguments(parser)`` and ``run(args) -> int`` (the exit code).
"""
