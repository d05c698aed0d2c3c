"""PDDLStream-compatible streams: the stream.pddl language and the generator wrappers.

This layer imports only ``coast_z3.pddl``; the refinement loop (planned) instantiates streams
optimistically and samples them.
"""

from .generator import (
    INF,
    BoundedGenerator,
    Output,
    WildOutput,
    empty_gen,
    fn_from_constant,
    from_constant,
    from_fn,
    from_gen_fn,
    from_list_fn,
    from_list_gen_fn,
    from_sampler,
    from_test,
    get_next,
    negate_test,
    universe_test,
)
from .parser import (
    FunctionDecl,
    PredicateDecl,
    RuleDecl,
    StreamDecl,
    StreamPDDL,
    parse_stream_pddl,
)

__all__ = [
    "INF", "BoundedGenerator", "FunctionDecl", "Output", "PredicateDecl", "RuleDecl",
    "StreamDecl", "StreamPDDL", "WildOutput", "empty_gen", "fn_from_constant", "from_constant",
    "from_fn", "from_gen_fn", "from_list_fn", "from_list_gen_fn", "from_sampler", "from_test",
    "get_next", "negate_test", "parse_stream_pddl", "universe_test",
]
