"""System identification of the wheels (thesis chapter 6, section 7.3): experiment, estimates, fits."""
