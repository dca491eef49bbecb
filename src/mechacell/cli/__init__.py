"""The ``mechacell`` command: thin Typer layers over the library."""
