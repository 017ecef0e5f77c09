"""`python -m basestation.dashboard ARGS` is `basestation dashboard ARGS` (evolve --dashboard runs it)."""

import sys

from basestation.cli import app

app(["dashboard", *sys.argv[1:]], prog_name="basestation")
