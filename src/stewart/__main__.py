"""`python -m stewart` is the `stewart` command."""

from .cli import main

main()
