"""polyopt.symbolic (see ../shared/DESIGN.md)."""
