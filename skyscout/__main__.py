import sys

from skyscout.sim.cli.main import main

sys.exit(main())
