"""`python -m cram` is the `cram` command."""

from .cli import main

raise SystemExit(main())
