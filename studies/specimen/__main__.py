"""/usr/bin/python3 -m studies.specimen ... (studies/specimen/cli.py)."""
from studies.specimen.cli import main

raise SystemExit(main())
