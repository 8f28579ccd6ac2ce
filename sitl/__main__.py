"""`python -m sitl ...`: the same as `gcs sitl ...`."""

import sys

from sitl.cli import main

sys.exit(main())
