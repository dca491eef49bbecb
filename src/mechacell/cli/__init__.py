"""The ``mechacell`` command: thin Typer layers over the library.

The command modules import the library inside each command, not at their top: a command
loads only what it runs, so ``mechacell --help`` and a light command start without
numba's kernels, torch or the device scenarios (start-up, 1.1-1.3 s for ``--help`` on
the 2-core VM). The library's own modules import at module level.
"""
