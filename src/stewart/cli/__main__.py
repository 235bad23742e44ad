"""``python -m stewart.cli`` is the ``stewart`` command, as ``python -m stewart`` is."""

from . import main

main()
