"""polyopt.codegen (see ../shared/DESIGN.md)."""
