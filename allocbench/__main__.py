"""`python -m allocbench` runs the command line."""

import sys

from allocbench.cli import main

sys.exit(main())
