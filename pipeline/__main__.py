"""``python -m pipeline`` runs the ``hamp`` command line."""

from pipeline.cli import main

raise SystemExit(main())
