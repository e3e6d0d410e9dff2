"""The studies: one module per study, and their registry."""
