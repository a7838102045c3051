"""python -m flipbot_jax.export OUT/checkpoints EXPORT_DIR"""

import sys

from flipbot_jax.export.export import main

sys.exit(main())
