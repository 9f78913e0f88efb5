import sys

from mtusp.cli import main

sys.exit(main())
