"""The depth column: its grid, the effects of the momentum balance, the py-pde PDEs and their compiled kernels."""
