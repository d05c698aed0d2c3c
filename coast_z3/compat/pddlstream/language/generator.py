"""``pddlstream.language.generator``."""

from coast_z3.streams.generator import (  # noqa: F401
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
