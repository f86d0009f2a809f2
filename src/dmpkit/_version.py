"""The package version, read from the installed distribution's metadata (one place: pyproject)."""

from importlib import metadata

try:
    __version__ = metadata.version("dmpkit")
except metadata.PackageNotFoundError:  # a source tree that was never installed
    __version__ = "0+unknown"
