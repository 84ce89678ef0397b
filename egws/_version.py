"""The version of egws, read by pyproject.toml (``[tool.setuptools.dynamic]``) and by ``egws.__version__``."""

__version__ = "0.1.0"
