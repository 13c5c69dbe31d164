"""``python -m clients``: the ``pathchase`` command line."""

from clients.cli import main

main()
