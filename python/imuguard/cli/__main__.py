"""``python -m imuguard.cli``: the same as the ``imuguard`` console script."""

from . import main

raise SystemExit(main())
