"""polyopt.sos (see ../shared/DESIGN.md)."""
