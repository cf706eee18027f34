"""Plain, slow reference implementations (test oracles) that the fast kernels are compared
against; each module's docstring names the fast functions it pins."""
