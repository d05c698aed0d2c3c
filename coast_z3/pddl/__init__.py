"""The symbolic model: PDDL reader and writer, grounding, and the plan validator."""

from .ground import ground
from .model import (
    Action,
    Atom,
    Axiom,
    Domain,
    Predicate,
    Problem,
    TypedName,
)
from .parser import load_domain, load_problem, parse_domain, parse_problem
from .task import GroundAction, GroundTask
from .validate import PlanStep, Simulator, ValidationResult, read_plan, validate_plan
from .writer import domain_to_pddl, problem_to_pddl

__all__ = [
    "Action", "Atom", "Axiom", "Domain", "GroundAction", "GroundTask", "PlanStep", "Predicate",
    "Problem", "Simulator", "TypedName", "ValidationResult", "domain_to_pddl", "ground",
    "load_domain", "load_problem", "parse_domain", "parse_problem", "problem_to_pddl",
    "read_plan", "validate_plan",
]
