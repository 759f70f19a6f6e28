"""``python -m mtvideo`` runs the command line."""

from mtvideo.cli import main

main()
