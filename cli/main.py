"""The ``apl`` console script: parse, call the library, print; errors as one line."""

from __future__ import annotations

import sys

import typer
from typer.exceptions import TyperException

from apl.registry import PluginError

from . import learn, pddl, plan, plugins, render, report, results, sweep, validate  # noqa: F401  (modules register their commands on the app)
from .app import app


def _error(message: object) -> None:
    print(f"apl: error: {message}", file=sys.stderr)
    sys.exit(2)


_INTERRUPTED = 130  # the shell's code for a process stopped by SIGINT (128 + 2)


def _interrupted() -> None:
    print(
        "apl: interrupted; what was saved is kept (resume a run with --resume RUN)",
        file=sys.stderr,
    )
    sys.exit(_INTERRUPTED)


def main() -> None:
    """Run the app; usage errors and library errors become one line and exit code 2."""
    try:
        # prog_name: usage lines and the completion variable (_APL_COMPLETE) say "apl" however
        # it was started (the console script, python -m apl.cli.main, a test)
        code = app(prog_name="apl", standalone_mode=False)  # the code of a typer.Exit inside
        if code == _INTERRUPTED:  # typer turns Ctrl-C into this code, not an exception
            _interrupted()
        sys.exit(code if isinstance(code, int) else 0)
    except typer.Exit as done:
        sys.exit(done.exit_code)
    except (typer.Abort, KeyboardInterrupt):
        _interrupted()
    except TyperException as err:  # usage errors: unknown option, bad value
        format_message = getattr(err, "format_message", None)
        _error(format_message() if callable(format_message) else err)
    except KeyError as err:
        _error(err.args[0] if err.args else err)
    except (PluginError, ValueError, FileNotFoundError) as err:
        _error(err)


if __name__ == "__main__":  # python -m apl.cli.main: as the console script does
    from .entry import run

    run()
