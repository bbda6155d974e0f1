"""``python -m vigia.cli``: the ``vigia`` command."""

import sys

from vigia.cli import main

sys.exit(main())
