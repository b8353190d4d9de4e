"""What every rtot command does around its work: LeRobot's logging, the device plugins where it needs them, a
shipped config taken by name, and an error a user can act on said in one line (exit 1) instead of a traceback.
`kill -TERM` stops a command as Ctrl-C does (each keeps what it saved: a recording writes every finished
episode and finalizes its dataset), with one line and the shell's exit status (143, 130). `RTOT_TRACEBACK=1`
shows the traceback."""

from __future__ import annotations

import argparse
import logging
import os
import signal
import sys
from collections.abc import Callable
from unittest import mock

import yaml
from draccus.utils import ParsingError
from lerobot.utils.import_utils import register_third_party_plugins
from lerobot.utils.utils import init_logging

from ..shipped import with_shipped_config

# what bad input, a missing file, a device that does not answer or a failed write raise; the messages name the fix
USER_ERRORS = (ValueError, OSError, RuntimeError, yaml.YAMLError)


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised where Ctrl-C's KeyboardInterrupt would be, so the same clean-up runs."""


def _terminated(signum: int, frame: object) -> None:
    raise Terminated


def _usage_error(parser: argparse.ArgumentParser, message: str) -> None:
    """argparse's error without the usage before it: for LeRobot's configs that is hundreds of lines, and the one
    that matters is the last."""
    parser.exit(2, f"{parser.prog}: error: {message}  (--help lists every option)\n")


def _check_text(args: list[str]) -> None:
    """An argument that is not UTF-8 (Python keeps its bytes as surrogates) is named before YAML refuses it."""
    for arg in args:
        try:
            arg.encode()
        except UnicodeEncodeError:
            raise ValueError(f"{arg.split('=', 1)[0]} is not valid UTF-8 text: pass it as text (e.g. a secret as "
                             "its hex digits)") from None


def run_cli(cli: Callable[[], object], plugins: bool = False, configs: str | None = None) -> None:
    """Run `cli` (a `parser.wrap` function); `configs`: the kind of shipped config `--config_path` may name."""
    init_logging()
    signal.signal(signal.SIGTERM, _terminated)
    if plugins:  # third-party robots and teleoperators (LeRobot's own CLIs do the same)
        register_third_party_plugins()
    try:
        _check_text(sys.argv[1:])
        if configs:
            sys.argv = with_shipped_config(sys.argv, configs)
        with mock.patch.object(argparse.ArgumentParser, "error", _usage_error):
            cli()
    except (*USER_ERRORS, ParsingError) as e:
        cause = e.__cause__ if isinstance(e, ParsingError) else e  # a config's own check, raised while parsing
        if os.environ.get("RTOT_TRACEBACK") or not isinstance(cause, USER_ERRORS):
            raise
        logging.getLogger("lerobot_rtot").error("%s: %s  (RTOT_TRACEBACK=1 shows where)", type(cause).__name__,
                                                " ".join(str(cause).split()))  # YAML's marks span lines
        sys.exit(1)
    except KeyboardInterrupt as e:
        if os.environ.get("RTOT_TRACEBACK"):
            raise
        term = isinstance(e, Terminated)
        logging.getLogger("lerobot_rtot").error("stopped by %s; what was saved is kept (the lines above say what)",
                                                "SIGTERM" if term else "Ctrl-C")
        sys.exit(128 + (signal.SIGTERM if term else signal.SIGINT))
