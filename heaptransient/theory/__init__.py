"""The paper's steady theory: closed forms, μ(I) and its regularisations, the feed theory, units. Imports no solver, py-pde, numba or matplotlib."""
