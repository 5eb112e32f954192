import sys

from hoopjax.cli import main

sys.exit(main())
