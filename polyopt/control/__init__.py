"""polyopt.control (see ../shared/DESIGN.md)."""
