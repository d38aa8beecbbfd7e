"""``python -m ngf_spectral`` runs the command-line interface."""

import sys

from ngf_spectral.cli.main import main

sys.exit(main())
