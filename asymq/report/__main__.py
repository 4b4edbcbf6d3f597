"""``python -m asymq.report <sweep or run dirs...> [--out DIR]`` (see asymq.report.build)."""

import sys

from asymq.report.build import main

sys.exit(main())
