"""mjchain's version, from its installed metadata (the one source is pyproject.toml): what the
package (`mjchain.__version__`), the run records and the logs name."""

from importlib.metadata import version as _version

__all__ = ["__version__"]

__version__ = _version("mjchain")
