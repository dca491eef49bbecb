"""``mechacell ik``: data sets for learned inverse kinematics."""

from __future__ import annotations

from pathlib import Path

import typer

from ._common import console, friendly_errors, print_json

app = typer.Typer(help="Learned inverse kinematics.", no_args_is_help=True)


@app.command("dataset")
@friendly_errors
def dataset_cmd(robot: str = typer.Argument(..., help="catalog name or robot TOML file"),
                n: int = typer.Option(10_000, help="number of unique joint samples"),
                seed: int = typer.Option(0, help="random seed"),
                out: Path = typer.Option(..., help="output .npz file (not overwritten)"),
                json_out: bool = typer.Option(False, "--json", help="print one JSON object")):
    """Unique random joint samples of the learned joints, their FK poses, a 70/15/15 split."""
    from ..ik.dataset import make_dataset
    from ..robotics import load_robot

    ds = make_dataset(load_robot(robot), n=n, seed=seed)
    path = ds.save(out)
    summary = {"out": str(path), "n": n, "train": int(ds.train.size), "val": int(ds.val.size),
               "test": int(ds.test.size), "meta": ds.meta}
    if json_out:
        print_json(summary)
        return
    console.print(f"wrote {path}: {n} samples ({ds.train.size} train, {ds.val.size} val, "
                  f"{ds.test.size} test) of {ds.meta['robot']}")
