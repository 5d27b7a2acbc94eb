"""`python -m socialdrive.cli` runs the `socialdrive` command."""

from socialdrive.cli import main

main()
