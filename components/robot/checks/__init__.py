"""The checks of `hexapod verify robot`, by subject: model (equations), FMU (physics of the built FMU), oracle
(FMU against the Python reference); harness.py is what they share. components/robot/verification.py lists them."""
