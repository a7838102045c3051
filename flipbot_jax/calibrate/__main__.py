import sys

from flipbot_jax.calibrate.cli import main

sys.exit(main())
