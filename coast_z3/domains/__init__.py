"""Planning domains shipped with coast-z3 (classical ones now; the TAMP domains later)."""
