"""What every command shares: one-sentence errors, warnings on standard error, the console."""

from __future__ import annotations

import contextlib
import functools
import sys
import warnings
from collections.abc import Callable, Iterator
from typing import Any, TypeVar

import typer
from rich.console import Console
from rich.text import Text  # user text is never parsed as rich markup ("[vehicles.X]" must survive)

from ttbsim.errors import TtbsimError

F = TypeVar("F", bound=Callable[..., Any])

#: Outside a terminal rich would wrap at 80 columns; the peak table needs about 90.
_WIDTH = None if sys.stdout.isatty() else 100
console = Console(width=_WIDTH)
err_console = Console(stderr=True, width=_WIDTH)


def handle_errors(func: F) -> F:
    """Turn a TtbsimError into ``error: <sentence>`` on stderr and exit code 1; show warnings."""

    @functools.wraps(func)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            try:
                return func(*args, **kwargs)
            except TtbsimError as exc:
                err_console.print(Text("error: ", style="bold red") + Text(str(exc)), highlight=False,
                                  soft_wrap=True)
                raise typer.Exit(code=1) from None
            finally:
                for w in caught:
                    err_console.print(Text("warning: ", style="yellow") + Text(str(w.message)), highlight=False,
                                      soft_wrap=True)

    return wrapper  # type: ignore[return-value]


@contextlib.contextmanager
def naming(path) -> Iterator[None]:
    """Errors raised inside name the scenario file they come from (the field is in the message); those of
    a flag (their sentence starts with it) are the command line's, not the file's."""
    try:
        yield
    except TtbsimError as exc:
        text = str(exc)
        if path is None or str(path) in text or text.startswith("--"):
            raise
        raise TtbsimError(f"{path}: {text}") from None
