"""``python -m egws.cli``: the ``egws`` command."""

import sys

from . import main

sys.exit(main())
