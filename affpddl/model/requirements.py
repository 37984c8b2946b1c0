"""PDDL requirement flags: which exist, which imply which, which affpddl reads.

Competition files often under-declare (gripper declares nothing, miconic's
`:adl` files use typing), so a feature used without its flag is a warning; an
unknown flag is an error.
"""

from __future__ import annotations

SUPPORTED = frozenset(
    {
        ":strips", ":typing", ":negative-preconditions", ":disjunctive-preconditions", ":equality",
        ":existential-preconditions", ":universal-preconditions", ":quantified-preconditions",
        ":conditional-effects", ":adl", ":action-costs", ":semantics",
    }
)
# Flags of PDDL 2.1-3.1 that name features affpddl does not plan with.  Declaring
# one is harmless (many domains declare :fluents for their action costs); using
# the feature is a syntax error that names it.
KNOWN_UNSUPPORTED = frozenset(
    {
        ":fluents", ":numeric-fluents", ":object-fluents", ":durative-actions", ":duration-inequalities",
        ":continuous-effects", ":derived-predicates", ":timed-initial-literals", ":preferences",
        ":constraints", ":time",
        # PDDL 1.2 (IPC 1998), still declared by some old domains
        ":action-expansions", ":foreach-expansions", ":dag-expansions", ":domain-axioms",
        ":subgoal-through-axioms", ":safety-constraints", ":expression-evaluation", ":open-world",
        ":true-negation", ":ucpop",
    }
)
KNOWN = SUPPORTED | KNOWN_UNSUPPORTED

IMPLIES = {
    ":adl": (
        ":strips", ":typing", ":negative-preconditions", ":disjunctive-preconditions", ":equality",
        ":quantified-preconditions", ":conditional-effects",
    ),
    ":quantified-preconditions": (":existential-preconditions", ":universal-preconditions"),
    ":fluents": (":numeric-fluents", ":object-fluents"),
    ":numeric-fluents": (":action-costs",),
    ":ucpop": (":adl",),
}


def closure(flags) -> frozenset[str]:
    """The declared flags and every flag they imply."""
    out = set()
    stack = [f.lower() for f in flags]
    while stack:
        flag = stack.pop()
        if flag not in out:
            out.add(flag)
            stack.extend(IMPLIES.get(flag, ()))
    return frozenset(out)
