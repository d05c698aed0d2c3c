"""The method registry: every name ``coast-z3 solve --method``, ``bench --methods`` and
``list-methods`` accept, and how each runs one problem.

A method is a :class:`MethodSpec`: a name, a one-line description, whether it talks to a VLM
(:class:`VLMUse`), whether it starts from a constraints file, the planner it fixes (the
paper's ``coast+fd`` is COAST's loop *with* Fast Downward), whether it carries state from
problem to problem of a domain (``viz-coast`` prompts once, on the first problem, and keeps
its constraints and conversation), and ``run(request) -> Solution``.

A user adds a method by registering it (``register_method``), in a module the command line
loads: ``coast-z3 --plugin my_methods.py bench --methods mine ...`` (a module name or a
``.py`` path; also ``COAST_Z3_PLUGINS=mod1,mod2`` or an installed package's entry point in
the group ``coast_z3.methods``). Bench workers load the same plugins before they run, so
the method runs the same in a child process or on a Dask worker (docs/cli.md).
"""

from __future__ import annotations

import enum
import importlib
import importlib.util
import os
import sys
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..errors import CoastZ3Error
from ..refine.defaults import DEFAULT_FEEDBACK_SIZE, DEFAULT_MAX_FAILURES, DEFAULT_MAX_TIME_S

if TYPE_CHECKING:
    from ..domains.registry import BundledDomain
    from ..streams.language import PDDLProblem, Solution

PLUGIN_ENV = "COAST_Z3_PLUGINS"
ENTRY_POINT_GROUP = "coast_z3.methods"


class UnknownMethod(CoastZ3Error):
    """A method name that nothing registered."""


class VLMUse(enum.Enum):
    """How a method depends on a vision-language model."""

    NONE = "none"  # never asks one
    OPTIONAL = "optional"  # asks one when given a provider; else starts from a constraints file
    REQUIRED = "required"  # cannot run without one


class VLMSession:
    """A VLM provider and what a method carries across the problems of one domain: the
    reasoner, i.e. its accepted constraints and its conversation (the paper prompts once, on
    the first problem, and reuses the file on the rest). One session per (method, domain,
    seed) chain; :meth:`close` ends its transcript."""

    def __init__(self, provider: Any, config: Any, *, transcript: str | os.PathLike | None
                 = None, versions_dir: str | os.PathLike | None = None,
                 command: str = "bench") -> None:
        self.provider = provider
        self.command = command
        self.config = config
        self.transcript_path = None if transcript is None else Path(transcript)
        self.versions_dir = None if versions_dir is None else Path(versions_dir)
        self.reasoner: Any = None
        self._record: Any = None

    def reasoner_for(self, domain: str, index: int, *, fresh_conversations: bool) -> Any:
        """The chain's reasoner, made on its first problem (whose picture it is shown)."""
        if self.reasoner is None:
            from ..vlm.context import context_for
            from ..vlm.reasoner import VisualReasoner
            from ..vlm.transcript import Transcript

            if self.transcript_path is not None:
                self.transcript_path.parent.mkdir(parents=True, exist_ok=True)
                self._record = Transcript(self.transcript_path)
                self._record.write("start", run={"command": self.command, "domain": domain,
                                                 "problem": index,
                                                 "provider": self.provider.name})
            self.reasoner = VisualReasoner(self.provider, context_for(domain, index),
                                           self.config, transcript=self._record,
                                           out_dir=self.versions_dir,
                                           fresh_conversations=fresh_conversations)
        return self.reasoner

    def close(self) -> None:
        if self._record is not None:
            self._record.close()
            self._record = None


@dataclass(frozen=True)
class RunRequest:
    """One problem for one method: the domain and index, the options of ``solve``, the
    constraints file to start from (None: none) and the VLM session (None: no VLM)."""

    domain: BundledDomain
    index: int
    planner: str = "auto"
    constraints: str | None = None
    seed: int = 0
    max_time: float = DEFAULT_MAX_TIME_S
    max_failures: int = DEFAULT_MAX_FAILURES
    feedback_size: int = DEFAULT_FEEDBACK_SIZE
    #: None: the method's own (coast: relevant; coast+fd, coast+z3: COAST's timesteps)
    coast_encoding: str | None = None
    #: PDDLStream's shared optimistic outputs in the incremental and viz-coast loops
    #: (``solve(shared_outputs=)``); None: solve's default
    shared_outputs: bool | None = None
    vlm: VLMSession | None = None
    #: the problem, when the caller built it already (a Shelf problem is a PyBullet world)
    built: PDDLProblem | None = field(default=None, compare=False)

    def problem(self) -> PDDLProblem:
        return self.built if self.built is not None else self.domain.problem(self.index)


Runner = Callable[[RunRequest], "Solution"]


@dataclass(frozen=True, slots=True)
class MethodSpec:
    name: str
    description: str
    run: Runner
    vlm: VLMUse = VLMUse.NONE
    #: starts from a constraints file (``--constraints``, ``--constraints-from``)
    takes_constraints: bool = False
    #: the planner the method fixes (None: ``--planner`` chooses)
    planner: str | None = None
    #: carries its constraints (and conversation) from problem to problem of a domain
    carries: bool = False
    #: the method-specific options of :class:`RunRequest` it reads (``coast_encoding``,
    #: ``shared_outputs``)
    accepts: frozenset[str] = frozenset()

    @property
    def needs_vlm(self) -> bool:
        return self.vlm is VLMUse.REQUIRED


# --------------------------------------------------------------------------- built-ins


def _refine(method: str) -> Runner:
    """A method of ``coast_z3.solve`` itself (the refinement loop, no VLM)."""

    def run(request: RunRequest) -> Solution:
        from ..refine.solve import solve

        # (shared outputs apply to the incremental and viz-coast loops only; COAST's queue
        # and exhaustive never share, whatever they are given)
        return solve(request.problem(), method=method, planner=request.planner,
                     constraints=request.constraints, max_time=request.max_time,
                     max_refinement_failures=request.max_failures, seed=request.seed,
                     feedback_size=request.feedback_size,
                     coast_encoding=request.coast_encoding if method.startswith("coast")
                     else None, shared_outputs=request.shared_outputs)

    return run


def _vlm(method: str) -> Runner:
    """A method of the VLM layer; ``viz-coast`` without a session is the loop with the
    starting constraints file and temporary blocks (no one to revise them)."""

    def run(request: RunRequest) -> Solution:
        from ..vlm.run import solve_with_vlm

        session = request.vlm
        if session is None:
            if method != "viz-coast":
                raise CoastZ3Error(f"method {method} needs a VLM provider")
            return _refine("viz-coast")(request)
        reasoner = None
        constraints = request.constraints
        if method != "vlm-only":
            reasoner = session.reasoner_for(request.domain.name, request.index,
                                            fresh_conversations=method == "no-feedback")
            if reasoner.current is not None:
                constraints = None  # carried from the previous problem: do not reload
        return solve_with_vlm(request.domain.context(request.index), method, session.provider,
                              session.config, planner=request.planner,
                              constraints_file=constraints, seed=request.seed,
                              max_time=request.max_time, max_failures=request.max_failures,
                              feedback_size=request.feedback_size, reasoner=reasoner,
                              transcript=session.transcript_path if reasoner is None
                              else None, shared_outputs=request.shared_outputs)

    return run


_COAST_OPTIONS = frozenset({"coast_encoding"})
_LOOP_OPTIONS = frozenset({"shared_outputs"})
_BUILTINS = (
    MethodSpec("viz-coast", "VLM-written constraints before search, feedback from planning "
               "(with a provider; else from a constraints file, temporary blocks only)",
               _vlm("viz-coast"), VLMUse.OPTIONAL, takes_constraints=True, carries=True,
               accepts=_LOOP_OPTIONS),
    MethodSpec("coast+fd", "the paper's COAST+FD baseline: COAST with Fast Downward",
               _refine("coast+fd"), planner="fd", accepts=_COAST_OPTIONS),
    MethodSpec("coast+z3", "the paper's COAST+Z3 baseline: COAST with the Z3 planner",
               _refine("coast+z3"), planner="z3", accepts=_COAST_OPTIONS),
    MethodSpec("incremental", "one state-action block per refinement failure, growing "
               "horizon (IDTMP)", _refine("incremental"), takes_constraints=True,
               accepts=_LOOP_OPTIONS),
    MethodSpec("vlm-only", "the VLM writes the task plan itself; streams ground it",
               _vlm("vlm-only"), VLMUse.REQUIRED),
    MethodSpec("no-feedback", "viz-coast, but every failure starts a fresh VLM conversation",
               _vlm("no-feedback"), VLMUse.REQUIRED, takes_constraints=True, carries=True,
               accepts=_LOOP_OPTIONS),
    MethodSpec("coast", "COAST: prefix blocks as PDDL rewrites, adaptive sampling, a queue of "
               "constraint sets (with --planner; blocks that ignore steps that cannot touch "
               "the failure)", _refine("coast"), accepts=_COAST_OPTIONS),
    MethodSpec("exhaustive", "PDDLStream's incremental algorithm: every stream on real values, "
               "round by round, then a plan over real facts", _refine("exhaustive")),
)

_METHODS: dict[str, MethodSpec] = {spec.name: spec for spec in _BUILTINS}
_plugins_loaded: set[str] = set()


def register_method(spec: MethodSpec, *, replace: bool = False) -> None:
    """Make ``spec`` available by its name to ``solve``, ``bench`` and ``list-methods``;
    ``replace=True`` overrides a method of that name (built-ins included)."""
    if not isinstance(spec, MethodSpec):
        raise CoastZ3Error(f"register_method takes a MethodSpec, not {type(spec).__name__}")
    if not spec.name or any(c.isspace() or c in ",[]" for c in spec.name):
        raise CoastZ3Error(f"a method name is one word without ',', '[' or ']', got "
                           f"{spec.name!r}")
    if spec.name in _METHODS and not replace:
        raise CoastZ3Error(f"a method named {spec.name!r} is already registered "
                           "(replace=True overrides it)")
    _METHODS[spec.name] = spec


def method_names() -> tuple[str, ...]:
    load_plugins()
    return tuple(_METHODS)


def get_method(name: str) -> MethodSpec:
    load_plugins()
    spec = _METHODS.get(name)
    if spec is None:
        raise UnknownMethod(f"unknown method {name!r}; registered methods: "
                            f"{', '.join(_METHODS)} (coast-z3 list-methods)")
    return spec


def load_plugin(reference: str) -> None:
    """Import a plugin once: a module name, or a path to a ``.py`` file (loaded under a
    name of its own, so two files called ``methods.py`` do not collide)."""
    if reference in _plugins_loaded:
        return
    try:
        if reference.endswith(".py"):
            path = Path(reference).resolve()
            name = "coast_z3_plugin_" + "".join(c if c.isalnum() else "_" for c in str(path))
            spec = importlib.util.spec_from_file_location(name, path)
            if spec is None or spec.loader is None or not path.is_file():
                raise CoastZ3Error(f"plugin {reference}: no such Python file")
            module = importlib.util.module_from_spec(spec)
            sys.modules[name] = module
            spec.loader.exec_module(module)
        else:
            importlib.import_module(reference)
    except ModuleNotFoundError as error:
        if error.name and reference.startswith(error.name):
            raise CoastZ3Error(f"plugin {reference!r} is not an importable module (a module "
                               "name on sys.path, or a path ending in .py)") from None
        raise
    _plugins_loaded.add(reference)


def load_plugins(extra: tuple[str, ...] | list[str] = ()) -> None:
    """Load ``COAST_Z3_PLUGINS``, the ``coast_z3.methods`` entry points and ``extra``."""
    for reference in [p.strip() for p in os.environ.get(PLUGIN_ENV, "").split(",")
                      if p.strip()] + list(extra):
        load_plugin(reference)
    if "<entry points>" not in _plugins_loaded:
        _plugins_loaded.add("<entry points>")
        from importlib.metadata import entry_points

        for point in entry_points(group=ENTRY_POINT_GROUP):
            loaded = point.load()  # a module registers on import; a function when called
            if callable(loaded):
                loaded()
