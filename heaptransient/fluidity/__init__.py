"""The non-local granular fluidity column: u(z, t) and the fluidity g(z, t) solved together."""
