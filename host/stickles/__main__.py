"""`python -m stickles` is the `stickles` command."""

from .cli import main

main()
