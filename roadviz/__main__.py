import sys

from roadviz.cli import main

sys.exit(main())
