import sys

from hexapod_cli.main import main

sys.exit(main())
