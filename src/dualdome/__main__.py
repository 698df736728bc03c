"""``python -m dualdome`` runs the dualdome command."""

import sys

from . import interrupt

interrupt.install()          # first: a signal during the imports below ends the command cleanly

try:
    from .cli import main
except BaseException as error:
    # A signal during the imports: our Interrupted, or the ImportError numpy's C import makes of it.
    exc = interrupt.consequence(error)
    if exc is None:
        raise
    interrupt.hold()
    exc.when, exc.note = "during start-up", "nothing written"
    print(f"dualdome: {exc}", file=sys.stderr)
    sys.exit(exc.exit_status)

sys.exit(main())
