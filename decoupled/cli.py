"""The ``decoupled`` command line.

Each sub-command lives in its own module under :mod:`decoupled.commands` and
provides ``add_parser(subparsers)`` and ``run(args) -> int``. Errors derived
from :class:`decoupled.errors.DecoupledError` become a one-line message on
stderr and exit status 2 (bad input), or 1 for a
:class:`~decoupled.errors.SimulationError` (a run that failed or diverged).
"""

from __future__ import annotations

import argparse
import importlib
import re
import signal
import sys

from decoupled import __version__
from decoupled.errors import DecoupledError, SimulationError

# Sub-command name -> module under decoupled.commands. Modules are imported
# lazily so that `decoupled --help` does not pay for importing pydrake.
COMMANDS = {
    "check": "check",
    "simulate": "simulate",
    "diagram": "diagram",
    "reproduce": "reproduce",
    "validate": "validate",
    "redesign": "redesign",
    "draw": "draw",
    "animate": "animate",
    "sweep": "sweep",
}


def _available_commands():
    for name, module_name in COMMANDS.items():
        try:
            module = importlib.import_module(f"decoupled.commands.{module_name}")
        except ModuleNotFoundError as e:
            if e.name == f"decoupled.commands.{module_name}":
                continue  # Not built yet.
            raise
        yield name, module


#: What argparse should take for a negative number rather than an option:
#: its own pattern knows neither exponents nor infinities ("--lead-gain -2e4").
_NEGATIVE_NUMBER = re.compile(
    r"^-(?:(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?|inf(?:inity)?|nan)$", re.IGNORECASE)


class _Parser(argparse.ArgumentParser):
    """Exits with status 2 and a one-line message on bad arguments; takes
    "-2e4" and "-inf" for values."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = _NEGATIVE_NUMBER

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {one_line(message)}\n")


def make_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="decoupled",
        description="Design for control on Drake: decoupled manipulators and "
        "simple per-joint controllers.",
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND",
                                       parser_class=_Parser)
    for _name, module in _available_commands():
        sub = module.add_parser(subparsers)
        sub.set_defaults(_run=module.run, _parser=sub)
    return parser


class _TerminalProgress:
    """One line on a terminal, rewritten in place, for runs that take a while."""

    def __init__(self, command: str):
        self.command, self.shown = command, False

    def __call__(self, what, t, duration, steps, elapsed):
        sys.stderr.write(f"\r{what}: t = {t:.4g} of {duration:g} s ({100 * t / duration:.0f} %), "
                         f"{steps} steps, {elapsed:.0f} s (Ctrl-C stops it)\x1b[K")
        sys.stderr.flush()
        self.shown = True

    def done(self):
        if self.shown:
            sys.stderr.write("\r\x1b[K")
            sys.stderr.flush()
            self.shown = False


def one_line(message: str) -> str:
    """``message`` with its unprintable characters escaped (a newline as \\n),
    so that a name the user typed cannot break the one-line error contract."""
    return "".join(c if c.isprintable() else repr(c)[1:-1] for c in str(message))


def say(command: str, message: str) -> None:
    """One line on stderr for ``decoupled COMMAND``: why a result failed, or a
    warning (bad input goes through the parser's ``error``)."""
    print(one_line(f"decoupled {command}: {message}"), file=sys.stderr)


def _error(progress, message: str) -> None:
    """``message`` on stderr, on a line of its own (the progress line cleared)."""
    if progress is not None:
        progress.done()
    print(one_line(message), file=sys.stderr)


def _terminal_progress(command: str):
    """A progress reporter if stderr is a terminal (never in pipes or logs)."""
    try:
        return _TerminalProgress(command) if sys.stderr.isatty() else None
    except (AttributeError, ValueError):
        return None


class Terminated(BaseException):
    """SIGTERM, raised in the main thread like KeyboardInterrupt for SIGINT."""


def _terminate(signum, frame):
    raise Terminated()


def parse_args(parser: argparse.ArgumentParser, argv=None) -> argparse.Namespace:
    """``parser.parse_args(argv)``, except that arguments no parser knows are
    refused by the sub-command's parser ("decoupled validate: error: ..."),
    not by the top-level one, which would not say which command refused them."""
    args, unknown = parser.parse_known_args(argv)
    if unknown:
        getattr(args, "_parser", parser).error(
            f"unrecognized arguments: {' '.join(unknown)}")
    return args


def main(argv=None) -> int:
    parser = make_parser()
    args = parse_args(parser, argv)
    if not getattr(args, "command", None):
        parser.print_help(sys.stderr)
        return 2
    previous = signal.signal(signal.SIGTERM, _terminate)
    progress = _terminal_progress(args.command)
    if progress is not None:
        from decoupled import stepping

        stepping.report_progress(progress)
    try:
        return int(args._run(args) or 0)
    except KeyboardInterrupt:
        _error(progress, f"decoupled {args.command}: interrupted")
        return 130
    except Terminated:
        _error(progress, f"decoupled {args.command}: terminated")
        return 143
    except SimulationError as e:
        # The input was accepted but the run failed (e.g. diverged): status 1.
        _error(progress, f"decoupled {args.command}: {e}")
        return 1
    except DecoupledError as e:
        _error(progress, f"decoupled {args.command}: error: {e}")
        return 2
    except SystemExit as e:
        # A DRAKE_DEMAND that input reached (pydrake turns it into SystemExit
        # with the message): the input is what Drake refused. A last resort;
        # the loaders check what they know Drake asserts on first.
        if isinstance(e.code, str) and e.code.startswith("Failure at "):
            _error(progress, f"decoupled {args.command}: error: Drake refused the input: "
                   f"{' '.join(e.code.split())}")
            return 2
        raise
    except BrokenPipeError:
        # The reader (e.g. `| head`) went away; that is not an error of ours.
        sys.stderr.close()
        return 0
    finally:
        signal.signal(signal.SIGTERM, previous)
        if progress is not None:
            progress.done()
            from decoupled import stepping

            stepping.report_progress(None)
