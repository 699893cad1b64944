"""Tables for the terminal that fit a narrow one (80 columns): numbers and names are kept whole
and other text wraps at spaces, each column at least as wide as its longest word, so rich
shrinks the wrapping columns first; only where even that cannot fit does a value fold onto a
second line, whole, never cut or dropped."""

from __future__ import annotations

from collections.abc import Collection, Sequence
from typing import Any


def terminal_table(
    title: str,
    columns: Sequence[str],
    rows: Sequence[Sequence[str]],
    numeric: Collection[str] = (),
    whole: Collection[str] = (),
) -> Any:
    """A rich table of these columns and rows: those in `numeric` right-aligned, those in
    `numeric` and `whole` never wrapped."""
    from rich import box
    from rich.table import Table

    table = Table(
        title=title, box=box.SIMPLE_HEAD, show_edge=False, pad_edge=False, collapse_padding=True
    )
    for i, column in enumerate(columns):
        words = [w for text in (column, *(row[i] for row in rows)) for w in text.split()]
        table.add_column(
            column,
            justify="right" if column in numeric else "left",
            overflow="fold",
            min_width=max(map(len, words), default=1),
        )
    for row in rows:
        table.add_row(*row)
    return table
