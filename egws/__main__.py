"""``python -m egws``: the ``egws`` command."""

import sys

from .cli import main

sys.exit(main())
