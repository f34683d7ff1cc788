"""``python -m withme`` runs the command line."""

import sys

from withme.cli import main

if __name__ == "__main__":
    sys.exit(main())
