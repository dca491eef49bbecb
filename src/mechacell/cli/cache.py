"""``mechacell cache``: where the design cache lives, emptying it, and compiling the
kernels ahead."""

from __future__ import annotations

import typer

from ._common import console, friendly_errors, print_json

app = typer.Typer(help="The on-disk caches: slow results (controller designs) and the "
                  "compiled kernels.",
                  no_args_is_help=True)


def _usable(folder) -> None:
    """A cache that is not a folder is skipped by the designs (they recompute); asked
    about it, say so instead of reporting it empty."""
    from ..errors import InputError

    if folder.exists() and not folder.is_dir():
        raise InputError(f"the cache folder {folder} is a file, so nothing is cached; point "
                         "MECHACELL_CACHE_DIR at a folder")


@app.command("info")
@friendly_errors
def info_cmd(json_out: bool = typer.Option(False, "--json", help="print one JSON object")):
    """The cache folder, its entries and their size."""
    from ..io.cache import cache_dir, cache_entries

    _usable(cache_dir())
    entries = cache_entries()
    out = {"dir": str(cache_dir()), "entries": len(entries),
           "bytes": sum(p.stat().st_size for p in entries)}
    if json_out:
        print_json(out)
        return
    console.print(f"{out['dir']}: {out['entries']} entries, {out['bytes'] / 1024:.1f} KiB "
                  "(set MECHACELL_CACHE_DIR to move it)")


@app.command("clear")
@friendly_errors
def clear_cmd(json_out: bool = typer.Option(False, "--json", help="print one JSON object")):
    """Remove every cached result (they are recomputed when next needed)."""
    from ..io.cache import cache_dir, clear_cache

    _usable(cache_dir())
    files, size = clear_cache()
    out = {"dir": str(cache_dir()), "removed": files, "bytes": size}
    if json_out:
        print_json(out)
        return
    console.print(f"removed {files} entries ({size / 1024:.1f} KiB) from {out['dir']}")


@app.command("warm")
@friendly_errors
def warm_cmd(processes: int = typer.Option(2, "--processes", help="processes compiling at "
                                           "once (one core each)"),
             json_out: bool = typer.Option(False, "--json", help="print one JSON object")):
    """Compile the kernels now (about a minute the first commands would otherwise pay
    after an install or an upgrade); what is compiled already is only loaded."""
    from ..warmup import warm

    out = warm(processes)
    if json_out:
        print_json(out)
        return
    total = sum(out["seconds"].values())
    console.print(f"compiled kernels are in {out['dir']} ({len(out['seconds'])} families, "
                  f"{total:.0f} s of work in {out['processes']} processes)")
