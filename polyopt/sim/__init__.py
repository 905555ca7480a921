"""polyopt.sim (see ../shared/DESIGN.md)."""
