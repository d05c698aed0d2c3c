"""SAT/SMT task planning: encodings of a ground task and incremental solver back ends."""
