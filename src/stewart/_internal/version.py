"""The package's version, in a module of its own: the foundation layer (``stewart.io`` writes it into
every output file) reads it here, below the package's public names (``stewart.__version__``)."""

__version__ = "0.1.0"
