"""`bco check-params`: params.yaml against its declared schema, the pipeline's first stage."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from bco import io, layout
from bco.cli.app import app
from bco.cli.common import wrote
from bco.cli.ui import info

STAMP = "params.yaml checked: every key known, every value of its type and in range\n"


@app.command("check-params")
def check_params(
    params: Annotated[Path, typer.Argument(help="Params file to check.")] = layout.PARAMS,
    stamp: Annotated[
        Path | None,
        typer.Option(
            help="Write a fixed stamp file once the check passes (the stages depend on it, so "
            "`dvc repro` stops before any work on a bad params file)."
        ),
    ] = None,
) -> None:
    """Check params.yaml: unknown or misspelled keys, wrong types and out-of-range values are
    refused, naming the key path.

    Example: bco check-params params.yaml
    """
    from bco.config import check_params as check

    outputs = io.Outputs(*([] if stamp is None else [stamp]))
    checked = check(params)
    with outputs.staged() as tmps:
        for tmp in tmps:
            io.write_text(tmp, STAMP)
    info(f"{params}: {len(checked.domains)} domains, every key known and in range")
    wrote(*outputs.paths)
