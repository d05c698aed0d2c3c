"""What a ``coast-z3 bench`` command asks for, turned into work units.

A :class:`WorkUnit` is what one worker runs: one method on one domain with one seed, over
one or more problems *in order of size*. A method that carries its constraints and
conversation from problem to problem (``viz-coast`` with a VLM: prompted once, on the first
problem) is one unit over all its problems, run in order; every other method is one unit per
problem, so the problems spread over the workers. Units are plain frozen data (picklable),
so a Dask worker runs them as a local child process does.

Constraints sources: a VLM (the method's own, label ``viz-coast``), ``--constraints-from
reference`` (the domain's hand-written file, label ``viz-coast[reference]``; with a VLM as
well, ``viz-coast[reference+vlm]``: the VLM revises it) or ``--constraints-from DIR``
(``DIR/<domain>.py``, label ``viz-coast[files]``). A VLM method with neither a provider nor
``--constraints-from`` is skipped with a message, never run as something else.
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..errors import CoastZ3Error, SourceError
from .methods import VLMUse, get_method

#: the paper's K (re-prompt threshold) per domain: Shelf 1, Packing 5, Cooking 1
PAPER_FEEDBACK_SIZE = {"shelf": 1, "packing": 5, "cooking": 1}
DEFAULT_FEEDBACK_SIZE = 5
REFERENCE = "reference"
MAX_CONSTRAINTS_BYTES = 1_000_000


@dataclass(frozen=True, slots=True)
class VLMOptions:
    """How a worker makes the VLM provider (a provider object does not cross processes)."""

    provider: str
    model: str | None = None
    base_url: str | None = None
    script: str | None = None
    replay: str | None = None
    max_tokens: int | None = None
    effort: str | None = None
    thinking_budget: int | None = None
    timeout_s: float | None = None

    def make(self) -> tuple[Any, Any]:
        from ..vlm.run import make_provider

        return make_provider(self.provider, model=self.model, base_url=self.base_url,
                             script=self.script, replay=self.replay,
                             max_tokens=self.max_tokens, effort=self.effort,
                             thinking_budget=self.thinking_budget, timeout_s=self.timeout_s)

    def model_name(self) -> str:
        """The model the rows name: as asked, or the provider's default."""
        provider, config = self.make()
        return config.model or getattr(provider, "default_model", "") or self.provider


@dataclass(frozen=True, slots=True)
class BenchConfig:
    domains: tuple[str, ...]
    methods: tuple[str, ...]
    out: str
    problems: str | None = None  # "0:10,25"; None: the whole benchmark set
    seeds: tuple[int, ...] = (0,)
    planner: str = "auto"
    constraints_from: str | None = None  # "reference" or a directory of <domain>.py
    feedback_size: int | None = None  # None: the paper's K of each domain
    time_limit: float = 600.0
    max_failures: int = 100
    vlm: VLMOptions | None = None
    plugins: tuple[str, ...] = ()
    retry_errors: bool = False
    #: replay every solved plan with physics (simulated domains): the row's ``execution``
    execute: bool = False
    #: shared optimistic outputs for the methods that accept them (None: solve's default)
    shared_outputs: bool | None = None
    #: the robustness preset's shape: each seed is a trial over ``problems`` in order
    preset: str | None = None


@dataclass(frozen=True, slots=True)
class Problem:
    index: int
    size: int | None


@dataclass(frozen=True, slots=True)
class WorkUnit:
    label: str
    method: str
    constraints_source: str  # vlm, reference, reference+vlm, files:DIR, none
    domain: str
    seed: int
    problems: tuple[Problem, ...]
    planner: str
    time_limit: float
    max_failures: int
    feedback_size: int
    model: str | None = None
    vlm: VLMOptions | None = None
    constraints_text: str | None = None
    plugins: tuple[str, ...] = ()
    run_dir: str | None = None  # transcripts and constraint versions of VLM chains
    #: a resumed chain starts from the constraints its last finished problem used
    carried_text: str | None = None
    #: replay each solved plan with physics and record ``execution`` in its row
    execute: bool = False
    #: ``RunRequest.shared_outputs`` (None for a method that does not accept it)
    shared_outputs: bool | None = None

    def keys(self) -> list[tuple[Any, ...]]:
        return [(self.label, self.domain, p.index, self.seed, self.model)
                for p in self.problems]

    def name(self, problem: Problem | None = None) -> str:
        where = f"{self.domain}/{problem.index}" if problem else self.domain
        return f"{self.label} {where} seed {self.seed}"


def parse_problems(text: str | None, size: int) -> list[int]:
    """``0:10,25`` -> [0..9, 25]: Python slices and indices, each checked against ``size``."""
    if text is None or text.strip() in ("", "all"):
        return list(range(size))
    chosen: list[int] = []
    for part in text.split(","):
        part = part.strip()
        try:
            if ":" in part:
                bounds = part.split(":")
                if len(bounds) > 3:
                    raise ValueError(part)
                picked = range(size)[slice(*(int(b) if b else None for b in bounds))]
                if not picked:
                    raise CoastZ3Error(f"--problems {part!r} selects no problem of 0-{size - 1}")
                chosen.extend(picked)
            else:
                index = int(part)
                if not 0 <= index < size:
                    raise CoastZ3Error(f"--problems {index} is outside 0-{size - 1}")
                chosen.append(index)
        except ValueError:
            raise CoastZ3Error(f"--problems takes indices and slices like 0:10,25, not "
                               f"{part!r}") from None
    return sorted(set(chosen))


def parse_seeds(text: str) -> tuple[int, ...]:
    try:
        seeds = tuple(int(s) for s in text.split(",") if s.strip())
    except ValueError:
        raise CoastZ3Error(f"--seeds takes integers like 0,1,2, not {text!r}") from None
    if not seeds:
        raise CoastZ3Error("--seeds names no seed")
    return seeds


def _constraints_for(config: BenchConfig, bundled: Any) -> tuple[str, str] | None:
    """(source, text) of the ``--constraints-from`` file for ``bundled``, or None."""
    origin = config.constraints_from
    if origin is None:
        return None
    if origin == REFERENCE:
        return REFERENCE, bundled.reference_constraints
    path = Path(origin) / f"{bundled.name}.py"
    if not Path(origin).is_dir():
        raise CoastZ3Error(f"--constraints-from is 'reference' or a directory of "
                           f"<domain>.py files; {origin} is not a directory")
    if not path.is_file():
        raise CoastZ3Error(f"--constraints-from {origin}: no {path.name} for domain "
                           f"{bundled.name}")
    from ..textfile import read_text_file

    return (f"files:{Path(origin).resolve()}",
            read_text_file(path, max_bytes=MAX_CONSTRAINTS_BYTES, error=SourceError,
                           what="constraints file"))


def plan_units(config: BenchConfig, done: Iterable[tuple[Any, ...]] = (),
               carried: dict[tuple[Any, ...], str] | None = None
               ) -> tuple[list[WorkUnit], list[str]]:
    """The units still to run (``done`` keys are left out) and the skip messages."""
    from ..domains.registry import get_domain

    done = set(done)
    carried = carried or {}
    model = config.vlm.model_name() if config.vlm is not None else None
    units: list[WorkUnit] = []
    messages: list[str] = []
    specs = {name: get_method(name) for name in config.methods}
    for domain_name in config.domains:
        bundled = get_domain(domain_name)
        indices = parse_problems(config.problems, bundled.size)
        sizes = {i: bundled.problem_sizes(i) if bundled.problem_sizes else None
                 for i in indices}
        problems = [Problem(i, sizes[i]) for i in
                    sorted(indices, key=lambda i: (sizes[i] if sizes[i] is not None else -1,
                                                   i))]
        given = _constraints_for(config, bundled)
        feedback = (config.feedback_size if config.feedback_size is not None
                    else PAPER_FEEDBACK_SIZE.get(domain_name, DEFAULT_FEEDBACK_SIZE))
        for name, spec in specs.items():
            shape = _shape(name, spec, config, given)
            if isinstance(shape, str):
                if shape not in messages:
                    messages.append(shape)
                continue
            label, source, text, uses_vlm = shape
            unit_model = model if uses_vlm else None
            base = WorkUnit(label, name, source, domain_name, 0, (), spec.planner or
                            config.planner, config.time_limit, config.max_failures, feedback,
                            unit_model, config.vlm if uses_vlm else None, text, config.plugins,
                            str(Path(config.out).resolve() / "vlm") if uses_vlm else None,
                            execute=config.execute,
                            shared_outputs=config.shared_outputs
                            if "shared_outputs" in spec.accepts else None)
            for seed in config.seeds:
                todo = tuple(p for p in problems
                             if (label, domain_name, p.index, seed, unit_model) not in done)
                if not todo:
                    continue
                unit = dataclasses.replace(base, seed=seed)
                if spec.carries and uses_vlm:
                    key = (label, domain_name, seed, unit_model)
                    units.append(dataclasses.replace(unit, problems=todo,
                                                     carried_text=carried.get(key)))
                else:
                    units.extend(dataclasses.replace(unit, problems=(p,)) for p in todo)
    return units, messages


def _shape(name: str, spec: Any, config: BenchConfig, given: tuple[str, str] | None
           ) -> tuple[str, str, str | None, bool] | str:
    """(label, constraints source, constraints text, uses the VLM) of a method, or why it
    is skipped."""
    has_vlm = config.vlm is not None
    if spec.vlm is VLMUse.REQUIRED and not has_vlm:
        return (f"skipped {name}: it needs a VLM (--provider P --model M, with the provider's "
                "API key); --constraints-from cannot stand in for one")
    if spec.vlm is VLMUse.NONE:
        return name, "none", None, False
    if has_vlm:
        if given is None:
            return name, "vlm", None, True
        source = f"{given[0].split(':')[0]}+vlm"
        return f"{name}[{source}]", source, given[1], True
    if given is None:
        return (f"skipped {name}: no VLM provider (--provider P --model M, with the "
                "provider's API key) and no --constraints-from reference|DIR; results "
                "from a reference file are never reported as a VLM's")
    source_word = given[0].split(":")[0]
    return f"{name}[{source_word}]", given[0], given[1], False


def units_total(units: Sequence[WorkUnit]) -> int:
    return sum(len(u.problems) for u in units)


def default_workers() -> int:
    return max(1, len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity")
               else os.cpu_count() or 1)
