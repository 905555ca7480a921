"""polyopt.mpc (see ../shared/DESIGN.md)."""
