"""`python -m sphdmg.tools.bench CASE.json`: one timed case in a fresh interpreter."""

import sys

from .speed import child

child(sys.argv[1])
