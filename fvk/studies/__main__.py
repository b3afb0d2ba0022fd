import sys

from fvk.studies.core import main

sys.exit(main())
