"""The package version, importable by every layer (the top package is the public facade)."""

__version__ = "0.1.0"
