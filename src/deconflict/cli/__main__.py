"""``python -m deconflict.cli``: the console script."""

from deconflict.cli import main

main()
