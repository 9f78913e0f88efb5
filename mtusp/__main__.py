import sys

from mtusp.app import main

sys.exit(main())
