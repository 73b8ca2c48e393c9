import sys

from humanoid_primitives.cli import main

sys.exit(main())
