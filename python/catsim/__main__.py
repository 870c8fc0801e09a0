"""``python -m catsim``: the same command line as the ``catsim`` script."""

from catsim.cli import main

raise SystemExit(main())
