"""Sampling a stream plan: the samplers and the two binding strategies.

:class:`Samplers` keeps one generator per stream instance (stream, real inputs, and for a
fluent stream the facts it was given) across iterations, with the outputs drawn so far and
per-stream statistics (COAST orders streams by them). A binding strategy binds a stream
plan's optimistic outputs to real values: :func:`bind` samples in order and retries with an
input's next sample when a later result fails (the loop of ``incremental`` and
``viz-coast``); :func:`bind_queue` is COAST's best-first queue over partial bindings within a
time budget.
"""

from __future__ import annotations

import heapq
import itertools
import logging
import time
from collections.abc import Callable, Iterator
from typing import Any

from ..errors import StreamFunctionError
from ..pddl.model import Atom
from ..streams.generator import BoundedGenerator, WildOutput, get_next
from ..streams.optimistic import StreamResult, is_rule
from ..streams.problem import LoadedProblem
from .replay import first_use
from .result import SamplingStats, StreamStats

LOG = logging.getLogger("coast_z3.refine")


class Samplers:
    """One generator per (stream, real inputs), kept across iterations (no resampling of
    what already failed or succeeded unless asked for more)."""

    def __init__(self, loaded: LoadedProblem, attempts: int, fail_fast: bool = False,
                 deadline: float | None = None) -> None:
        self.loaded = loaded
        self.attempts = attempts
        self.fail_fast = fail_fast
        self.deadline = deadline
        self.errors: list[dict[str, Any]] = []
        self.generators: dict[tuple, Iterator] = {}
        self.enumerated: set[tuple] = set()
        self.outputs: dict[tuple, list[tuple]] = {}
        self.calls = 0
        self.discarded = 0
        self.time_s = 0.0
        # per stream: [draws, draws that produced output, seconds]
        self.per_stream: dict[str, list] = {}
        self.wild_facts: list[tuple[str, tuple]] = []

    def _unwrap(self, stream: str, output) -> tuple:
        """An output tuple; a ``WildOutput`` gives its values, and its extra facts are kept
        (``wild_facts``: true facts about real values, reported with the solution)."""
        if isinstance(output, WildOutput):
            self.wild_facts.extend((stream, tuple(fact)) for fact in output.facts)
            return tuple(output.values)
        return tuple(output)

    def record(self, stream: str, produced: bool, seconds: float) -> None:
        entry = self.per_stream.setdefault(stream, [0, 0, 0.0])
        entry[0] += 1
        entry[1] += int(produced)
        entry[2] += seconds

    def expected_cost(self, result: StreamResult) -> tuple[bool, float]:
        """COAST's stream order: streams that have failed before first, cheapest expected
        cost (success rate x mean time) first among them; untried streams count as sure.
        A ``StreamInfo(p_success=..., overhead=...)`` given for the stream replaces the
        measured rate and time, as PDDLStream's stream ordering uses them: PDDLStream's
        packing example rates its collision tests 1e-3 to 1e-1, so they run right after the
        poses they test and before the inverse kinematics (3 s a call there) of a pose that
        collides."""
        draws, successes, seconds = self.per_stream.get(result.stream.name, (0, 0, 0.0))
        info = self.loaded.stream_info.get(result.stream.name)
        prior = getattr(info, "p_success", None)
        overhead = getattr(info, "overhead", None)
        mean = seconds / draws if draws else 0.0
        if overhead is not None:
            mean = float(overhead)
        if prior is not None:
            return (float(prior) >= 1.0, float(prior) * mean)
        if not draws:
            return (True, mean)
        rate = successes / draws
        return (rate >= 1.0, rate * mean)

    def summary(self) -> SamplingStats:
        """What sampling did, for a result's stats (every refinement loop reports this)."""
        return SamplingStats(self.time_s, self.calls, self.discarded, tuple(self.errors),
                             self.report(), tuple(fact for _, fact in self.wild_facts))

    def report(self) -> dict[str, StreamStats]:
        return {name: StreamStats(d, k, round(t, 6))
                for name, (d, k, t) in sorted(self.per_stream.items())}

    @staticmethod
    def key(stream: str, inputs: tuple[str, ...], fluents: frozenset[Atom] | None) -> tuple:
        return (stream, inputs) if fluents is None else (stream, inputs, fluents)

    def can_give_more(self, result: StreamResult, inputs: tuple[str, ...]) -> bool:
        """Could the instance of ``result`` on the real ``inputs`` still give a new output?
        Not a test, not a fluent stream (a new state is a new instance), not one that has
        given all it has."""
        return bool(result.stream.outputs) and not result.stream.fluents and self.key(
            result.stream.name, inputs, None) not in self.enumerated

    def first(self, stream: str, inputs: tuple[str, ...],
              fluents: frozenset[Atom] | None = None, index: int = 0) -> tuple | None:
        """Output tuple number ``index`` of the instance, drawing (up to ``attempts`` times)
        until there is one. Outputs are kept: a pose that collides in one state may be fine
        in the next. A fluent stream gets ``fluents=``: the state's facts over its declared
        predicates, as value tuples; each distinct fluent state is its own instance."""
        if is_rule(stream):
            return ()  # a :rule's facts follow from its premises: nothing to evaluate
        key = self.key(stream, inputs, fluents)
        if len(self.outputs.get(key, ())) > index:
            return self.outputs[key][index]
        if key in self.enumerated:
            return None
        values = [self.loaded.session.value(x) for x in inputs]
        start = time.perf_counter()
        made = 0.0  # seconds the stream function took to build its iterator
        try:
            generator = self.generators.get(key)
            if generator is None:
                fn: Callable = self.loaded.stream_map[stream]
                if fluents is None:
                    generator = iter(fn(*values))
                else:
                    value = self.loaded.session.value
                    facts = [(a.predicate, *(value(x) for x in a.args))
                             for a in sorted(fluents, key=str)]
                    generator = iter(fn(*values, fluents=facts))
                self.generators[key] = generator
                # ``from_fn`` / ``from_test`` / ``from_list_fn`` call the user's function
                # right here: its time belongs to the stream's first draw
                made = time.perf_counter() - start
            for _ in range(self.attempts):
                if self.deadline is not None and time.monotonic() > self.deadline:
                    return None  # a generator that never yields is bounded by the budget
                self.calls += 1
                drawn = time.perf_counter()
                batch, done = get_next(generator)
                if isinstance(batch, WildOutput):  # a whole step as one WildOutput: its
                    # values are the step's output tuples (PDDLStream's list-fn shape)
                    self.wild_facts.extend((stream, tuple(f)) for f in batch.facts)
                    batch = list(batch.values)
                self.record(stream, bool(batch), time.perf_counter() - drawn + made)
                made = 0.0
                if batch is None:
                    batch = []
                if not isinstance(batch, (list, tuple)):
                    raise TypeError(f"a stream function must yield lists of output tuples, "
                                    f"got {type(batch).__name__}")
                if batch:
                    self.outputs.setdefault(key, []).extend(self._unwrap(stream, o)
                                                            for o in batch)
                    if len(self.outputs[key]) > index:
                        return self.outputs[key][index]
                    continue
                if done:
                    self.enumerated.add(key)
                    return None
            return None
        except Exception as exc:  # the user's stream code: report it, count a failed sample
            if self.fail_fast:
                raise StreamFunctionError(f"stream {stream!r} raised {type(exc).__name__}: "
                                          f"{exc} on inputs {values!r}") from exc
            self.errors.append({"stream": stream, "inputs": repr(values),
                                "error": f"{type(exc).__name__}: {exc}"})
            self.enumerated.add(key)
            return None
        finally:
            self.time_s += time.perf_counter() - start



def instance_key(loaded: LoadedProblem, plan, states, result: StreamResult,
                  bindings: dict[str, str], samplers: Samplers
                  ) -> tuple[tuple, tuple[str, ...], frozenset[Atom] | None]:
    """The sampler key of ``result`` under ``bindings``, with what it is made of: the real
    inputs and, for a fluent stream, the facts over its fluent predicates in the state where
    it is used (None otherwise)."""
    inputs = tuple(bindings.get(x, x) for x in result.inputs)
    fluents = None
    if result.stream.fluents:
        at = states[first_use(loaded, plan, result, states)]
        fluents = frozenset(Atom(a.predicate, tuple(bindings.get(x, x) for x in a.args))
                            for a in at if a.predicate in result.stream.fluents)
    return samplers.key(result.stream.name, inputs, fluents), inputs, fluents



#: how many times in a row :func:`bind` draws a new output of the latest producer of a failed
#: result before it draws one of the producer bound before it instead: the later sample may
#: be hopeless next to the earlier one (a block placed in the middle of a small plate leaves
#: no room for the next block's gripper, whatever pose the next block gets)
STREAK = 3


def _output(samplers: Samplers, result: StreamResult, key: tuple, inputs: tuple[str, ...],
            fluents: frozenset[Atom] | None, index: int) -> tuple | None:
    """Output ``index`` of an instance; a finite instance that has given everything starts
    over (a grasp list tried to its end is tried again next to other samples)."""
    outputs = samplers.first(result.stream.name, inputs, fluents, index + result.copy)
    known = samplers.outputs.get(key, ())
    if outputs is None and key in samplers.enumerated and len(known) > result.copy:
        outputs = known[result.copy + index % (len(known) - result.copy)]
    return outputs


def _limit(samplers: Samplers, key: tuple) -> int:
    """How often in a row an instance is redrawn: ``STREAK``, or fewer when it has given all
    it has (a single output: never; a list of four grasps: three more)."""
    generator = samplers.generators.get(key)
    # a from_fn / from_list_fn that has given its list is done, though not yet marked so
    # (the sampler marks it when asked once more)
    if isinstance(generator, BoundedGenerator) and generator.enumerated:
        samplers.enumerated.add(key)  # what asking once more would find (refinement reads it)
    if key not in samplers.enumerated:
        return STREAK
    return min(STREAK, len(samplers.outputs.get(key, ())) - 1)


def depends_on(loaded: LoadedProblem, plan, states, result: StreamResult
                ) -> tuple[str, ...]:
    """The objects a result's outcome depends on: its inputs and, for a fluent stream, the
    arguments of its fluent facts where it is used (continuous_tamp/idtmp's motion collides
    with a block placed before: that block's pose is as much to blame as the motion's ends)."""
    if not result.stream.fluents:
        return result.inputs
    at = states[first_use(loaded, plan, result, states)]
    fluent = set(result.stream.fluents)
    return result.inputs + tuple(x for a in sorted(at, key=str) if a.predicate in fluent
                                 for x in a.args)


def _redrawable(samplers: Samplers, names: tuple[str, ...], used: dict[str, tuple],
                inputs_of: dict[tuple, tuple[str, ...]], position: dict[tuple, int]
                ) -> list[tuple]:
    """The instances that made ``names`` and can give another output, in the order they
    were bound; one that cannot (a single-output function: inverse kinematics of a pose)
    stands for the instances that made its own inputs (the pose's sampler), so a motion
    that fails between two IK configurations redraws the poses they were solved for."""
    found: set[tuple] = set()
    seen: set[tuple] = set()
    stack = [used[x] for x in names if x in used]
    while stack:
        key = stack.pop()
        if key in seen:
            continue
        seen.add(key)
        if _limit(samplers, key) > 0:
            found.add(key)
        else:
            stack.extend(used[x] for x in inputs_of.get(key, ()) if x in used)
    return sorted(found, key=lambda k: position[k])


def bind(loaded: LoadedProblem, plan, states, ordered: list[StreamResult],
          samplers: Samplers, resamples: int, budget_s: float | None = None,
          choice: dict[tuple, int] | None = None
          ) -> tuple[dict[str, str], StreamResult | None]:
    """Bind the stream plan's optimistic outputs to real values, in order. When a result
    fails and some of its inputs were sampled in this pass, the pass is retried with the
    next output of one of their producers: a colliding pose is a bad sample here, not yet a
    reason to block the action. The producer is the one bound last in the pass (conflict-
    directed backjumping: the samples between it and the failure had nothing to do with
    it), unless it has been redrawn ``STREAK`` times in a row since an earlier producer
    changed: then the one bound before it is redrawn (the earlier sample may leave no room
    for any later one). Before, only the last input's producer was ever redrawn, in the
    order of the test's inputs: on PDDLStream's packing example (five blocks on a small
    plate) the block placed first was redrawn while the one placed second sat where nothing
    fits, and every plan failed.

    Retries stop after ``resamples`` passes; with ``budget_s`` (PDDLStream's
    ``search_sample_ratio``: sampling is worth as much time as the replan it avoids), passes
    go on after those until ``budget_s`` seconds pass without a pass getting further into
    the stream plan than any before (five blocks on a small plate take tens of seconds of
    collision checks, and every block placed is progress). ``choice`` (which
    output of each instance to use next) may persist across calls, so a plan refined again
    continues with new samples. Returns the bindings and the result that failed (None:
    success)."""
    choice = {} if choice is None else choice
    failed: StreamResult | None = None
    bindings: dict[str, str] = {}
    cause: tuple[dict[str, str], StreamResult] | None = None  # the first failure: reported
    streak: dict[tuple, int] = {}  # draws of an instance since an earlier producer changed
    began = time.perf_counter()
    deepest = -1  # the furthest result a pass has reached: progress renews the budget
    for passes in itertools.count(1):
        bindings = {}
        used: dict[str, tuple] = {}  # optimistic output -> the sampler key that bound it
        position: dict[tuple, int] = {}  # sampler key -> where in the pass it was bound
        inputs_of: dict[tuple, tuple[str, ...]] = {}  # sampler key -> its result's inputs
        failed = None
        reached = 0
        for reached, result in enumerate(ordered):
            key, inputs, fluents = instance_key(loaded, plan, states, result, bindings,
                                                 samplers)
            outputs = _output(samplers, result, key, inputs, fluents, choice.get(key, 0))
            if outputs is None or len(outputs) != len(result.outputs):
                failed = result
                break
            position.setdefault(key, reached)
            if key not in inputs_of:
                inputs_of[key] = depends_on(loaded, plan, states, result)
            for name, value in zip(result.outputs, outputs):
                bindings[name] = loaded.session.intern(value)
                used[name] = key
        if failed is None:
            return bindings, None
        if cause is None:
            cause = (bindings, failed)
        if reached > deepest:
            deepest, began = reached, time.perf_counter()
        producers = _redrawable(samplers, depends_on(loaded, plan, states, failed), used,
                                inputs_of, position)
        if not producers:  # nothing sampled that could give anything else: no retry
            break
        target = next((k for k in reversed(producers)
                       if streak.get(k, 0) < _limit(samplers, k)), producers[0])
        LOG.debug("pass %d: %s failed; redraw %s (of %s)", passes, failed, target, producers)
        choice[target] = choice.get(target, 0) + 1  # its next sample
        streak[target] = streak.get(target, 0) + 1
        for key, at in position.items():  # what was bound after it meets a new context
            if at > position[target]:
                streak[key] = 0
        samplers.discarded += 1
        if passes >= max(1, resamples) and (
                budget_s is None or time.perf_counter() - began > budget_s):
            break
        if samplers.deadline is not None and time.monotonic() > samplers.deadline:
            break
    if failed is not None:
        LOG.info("binding failed after %d pass(es), %.1f s since a pass last got further; "
                 "furthest: result %d of %d, %s", passes, time.perf_counter() - began,
                 deepest + 1, len(ordered), ordered[max(0, deepest)])
    return cause if cause is not None else (bindings, failed)



def bind_queue(loaded: LoadedProblem, plan, states, ordered: list[StreamResult],
                samplers: Samplers, budget_s: float, next_index: dict[tuple, int]
                ) -> tuple[dict[str, str], StreamResult | None]:
    """COAST's binding queue: best-first over partial bindings of the stream plan.

    An entry is (bindings so far, the index of the next result to sample). The entry whose
    next instance has been sampled least goes first, then the one with fewer results to go,
    then the newest (COAST's ``PrioritizedBindings``). Popping samples that instance once
    more (``next_index`` per instance, kept across calls: a plan met again gets new samples);
    an output is pushed one step further, and the entry goes back for another sample while
    its instance can still produce. It stops at a complete binding, an empty queue, or when
    ``budget_s`` is spent once every instance of the plan has been tried. Returns the bindings
    and, on failure, the deepest result that could not be bound."""
    if not ordered:
        return {}, None
    counter = itertools.count()
    tries: dict[tuple, int] = {}
    queue: list[tuple] = []
    deepest: tuple[int, StreamResult] | None = None
    began = time.perf_counter()

    def key_of(index: int, bindings: dict[str, str]) -> tuple:
        return instance_key(loaded, plan, states, ordered[index], bindings, samplers)[0]

    def push(index: int, bindings: dict[str, str]) -> None:
        key = key_of(index, bindings)
        heapq.heappush(queue, (tries.get(key, 0), len(ordered) - index, -next(counter),
                               index, bindings))

    push(0, {})
    while queue:
        _, _, _, index, bindings = heapq.heappop(queue)
        result = ordered[index]
        key, inputs, fluents = instance_key(loaded, plan, states, result, bindings, samplers)
        if tries.get(key, 0) and time.perf_counter() - began > budget_s:
            break  # out of budget, and this instance has had its chance
        if samplers.deadline is not None and time.monotonic() > samplers.deadline:
            break
        tries[key] = tries.get(key, 0) + 1
        draw = next_index.get(key, 0) if result.stream.outputs else 0
        next_index[key] = draw + 1
        outputs = samplers.first(result.stream.name, inputs, fluents, draw)
        known = samplers.outputs.get(key, ())
        if outputs is None and key in samplers.enumerated and known:
            # an instance with nothing more to give (a function stream after its one
            # output) offers what it gave again: a later plan that needs it is not a failure
            outputs = known[draw % len(known)]
        if outputs is not None and len(outputs) == len(result.outputs):
            grown = dict(bindings)
            for name, value in zip(result.outputs, outputs):
                grown[name] = loaded.session.intern(value)
            if index + 1 == len(ordered):
                return grown, None
            push(index + 1, grown)
        elif deepest is None or index >= deepest[0]:
            deepest = (index, result)
            samplers.discarded += 1
        if result.stream.outputs and key not in samplers.enumerated:
            push(index, bindings)  # this instance may still give something else
    failed = deepest[1] if deepest is not None else ordered[0]
    return {}, failed
