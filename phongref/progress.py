"""A progress bar for long work, on stderr (rich), quiet when not a terminal."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from contextlib import contextmanager

from rich.console import Console
from rich.markup import escape
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

from phongref.text import printable

__all__ = ["progress_bar"]


@contextmanager
def progress_bar(label: str, total: int) -> Iterator[Callable[..., None]]:
    """Yield ``advance(item_name, steps=1)``; shows a bar of ``total`` steps on stderr.

    ``label`` and item names are plain text (file names, setup names): never
    read as rich markup (``[bold red]x.toml``) nor let through as control
    characters.
    """
    console = Console(stderr=True)
    columns = (TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(),
               TextColumn("{task.fields[item]}"), TimeElapsedColumn())
    with Progress(*columns, console=console, transient=False,
                  disable=not console.is_terminal) as progress:
        task = progress.add_task(escape(printable(label)), total=total, item="")

        def advance(item: str, steps: int = 1) -> None:
            progress.update(task, advance=steps, item=escape(printable(item)))

        yield advance
