"""The implicit solvers (py-pde solver classes): step control, schemes, Newton and linear systems. They know no scene."""
