import sys

from mtusp.app import console_main

sys.exit(console_main())
