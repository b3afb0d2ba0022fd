"""``python -m fvk.studies KIND ...`` is ``fvk study KIND ...``."""

import sys

from fvk.cli import main

sys.exit(main(["study"] + sys.argv[1:]))
