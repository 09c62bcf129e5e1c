# The package's version: the library version it is written against. The
# library's major version must match at import (checked in __init__.py).
__version__ = "0.1.0"
