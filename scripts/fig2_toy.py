"""``python scripts/fig2_toy.py [--out DIR]``: the same as ``python -m asymq.report.toy`` (Fig 2)."""

import sys

from asymq.report.toy import main

if __name__ == "__main__":
    sys.exit(main())
