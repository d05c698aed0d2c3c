"""The one source of the refinement layer's defaults.

``solve()``, ``refine()``, ``refine_coast()``, the skeleton refiners, the VLM layer and the
command line all read these, so a default is changed in one place. The time limit is 600 s,
the paper's and the command line's since it exists; ``refine()`` and ``refine_coast()`` had
60 s of their own before (a caller of ``refine()`` who relied on it passes ``max_time=60``).
"""

from __future__ import annotations

#: wall seconds a refinement run may take (``max_time``; ``--time-limit``)
DEFAULT_MAX_TIME_S = 600.0
#: refinement failures before a run gives up (status ``failure-limit``)
DEFAULT_MAX_FAILURES = 100
#: draws of one stream instance before it counts as producing nothing
DEFAULT_ATTEMPTS = 10
#: optimistic instantiation levels to start with
DEFAULT_MAX_LEVEL = 3
#: levels the method loop raises its bound to at most when no optimistic plan is left
DEFAULT_MAX_LEVELS = 12
#: COAST's sampling budget per stream plan: this x cumulative planning time, less sampling
DEFAULT_SEARCH_SAMPLE_RATIO = 1.0
#: timesteps a constraint set of COAST's ``timesteps`` encoding may grow to
DEFAULT_MAX_TIMESTEPS = 512
#: refinement failures viz-coast caches before its revision hook (the paper's K)
DEFAULT_FEEDBACK_SIZE = 5
