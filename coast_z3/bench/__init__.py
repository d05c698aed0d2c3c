"""Experiments: the method registry, ``coast-z3 bench`` (methods x domains x problems, rows in a
resumable JSONL, local or Dask workers) and ``coast-z3 report`` (the paper's figures and
tables). This layer sits above ``vlm`` and ``refine``: it may run any method of either."""
