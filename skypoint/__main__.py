"""``python -m skypoint`` runs the command line."""
from skypoint.cli.main import main

main()
