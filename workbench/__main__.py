"""``python -m workbench ...``: the ``workbench`` console script (:func:`workbench.cli.main.main`)."""

import sys

from workbench.cli.main import main

if __name__ == "__main__":
    sys.exit(main())
