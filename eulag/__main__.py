import sys

from eulag.tools.cli import main

sys.exit(main())
