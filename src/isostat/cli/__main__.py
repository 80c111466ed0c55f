import sys

from isostat.cli import main

sys.exit(main())
