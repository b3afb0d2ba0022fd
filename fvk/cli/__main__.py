import sys

from fvk.cli import main

sys.exit(main())
