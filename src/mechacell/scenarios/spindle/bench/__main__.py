"""``python -m mechacell.scenarios.spindle.bench``: redo the bench calibrations."""

from .calibrate import main

main()
