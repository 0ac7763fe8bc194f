"""Allow ``python -m toas_planner.cli``."""

from toas_planner.cli import console_main

console_main()
