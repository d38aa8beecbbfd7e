"""``python -m ngf_spectral`` runs the command-line interface."""

import sys

try:
    from ngf_spectral.cli.main import main
except KeyboardInterrupt:  # Ctrl-C while the package is still importing: the CLI's own answer
    print("ngf-spectral: interrupted", file=sys.stderr)
    sys.exit(130)

sys.exit(main())
