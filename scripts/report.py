"""``python scripts/report.py <sweep or run dirs...> [--out DIR]``: the same as ``python -m asymq.report``."""

import sys

from asymq.report.build import main

if __name__ == "__main__":
    sys.exit(main())
