"""``python -m swarm`` runs the command line, as the launcher does for its children."""

import sys

from swarm.cli import main

sys.exit(main())
