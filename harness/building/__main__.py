"""python -m harness.building {brake,vehicle} ...: the build command line (harness.building.cli)."""
import sys

from harness.building.cli import main

sys.exit(main())
