import sys

from paper_repro._main import main

sys.exit(main())
