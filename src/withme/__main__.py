"""``python -m withme`` runs the command line."""

import sys

from withme.cli import main

sys.exit(main())
