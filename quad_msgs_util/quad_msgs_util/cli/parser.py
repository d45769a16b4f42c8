"""
The argument parser of the command-line tools: a usage error is one line, exit code 2.

argparse prints the whole usage block before its error; with several tools chained in a
script the one line that says what was wrong got lost in it. ``<prog> --help`` still shows
the usage.
"""

from __future__ import annotations

import argparse
import sys
from typing import NoReturn


class OneLineErrorParser(argparse.ArgumentParser):
    """ArgumentParser whose errors are ``<prog>: error: <message>`` alone on stderr."""

    def error(self, message: str) -> NoReturn:
        """Print the one line and exit 2 (argparse's code for a usage error)."""
        sys.stderr.write(f'{self.prog}: error: {message}\n')
        sys.exit(2)
