"""System identification of the wheels (thesis 6.2, 7.3): experiment, estimates, fits."""
