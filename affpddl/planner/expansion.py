"""Algorithm 2 of the thesis (§6) made a search: expand failing conditions into PPAs.

The tree starts as a ReactiveSequence of the goal conditions.  It is ticked
against the predicted state from the initial state (affpddl.bt.tick; actions
change the state as their effects and RelationTuples say); when the root
fails, the first failing unexpanded condition c_f is expanded:

1. its RelationTuples name the dispositions it depends on; the actions that
   change one of them, or a subtype or supertype, are relevant (relevance.py),
   most specific first; a disposition no action can change is reported;
2. each relevant action is grounded (RefineActions): parameters fixed by the
   condition's entity, an `equality` tuple's value, a function relation's
   candidates drawn from its attachment's sampler, the rest over the typed
   objects; every grounding is pruned by checking the consequence: applied to
   the predicted state, the action must make c_f true;
3. the siblings of c_f that depend on a disposition the action changes are
   dependent: they must hold after it too, and join c_f as the PPA's
   postconditions (a sequence, linked to their upper-level counterparts); when
   the action changes the disposition by an equality for which the domain has
   a predicate (objectAtPose for pose), that predicate joins them, so that the
   PPA is done when what it does is done, not when c_f holds for another
   reason;
4. an action whose change of an entity is not one value (affinh, unknown:
   which grasp is not known) makes the parent action that depends on that
   entity dependent: the parent is brought down after it, linked;
5. a condition that held and was made false by an action of a later sibling
   subtree is a conflict: the first alternative moves that subtree before it
   (PA-BT), the next ones expand it.

Alternatives are tried depth first in that order; a branch whose tree cannot
tick to success backtracks to the next.  Limits: expansions and time.

6. the tree keeps the alternatives the search found, so that execution falls
   back without re-planning (`keep_alternatives`): once a tree is found, for
   each PPA on its main line (top down) the actions ranked after its own for
   the same condition are tried in their order, each in the found tree in
   the PPA's place and searched on (its own failing conditions expanded;
   all these searches together expand at most as many conditions as the
   search that found the tree).  One is kept when
   that search succeeds, it brings down the same actions, and the tree with
   it ticks to success against the predicted state both as before (the same
   plan) and with the PPA's first action failing (then running the
   alternative: a *fallback plan*, kept for the ports' numbers).  At most
   `max_alternatives` actions per condition (the first included; 1: none kept),
   an alternative's own subtree gets none, and a limit reached while looking
   ends the looking, not the plan.
"""

from __future__ import annotations

import copy
import itertools
import time
from dataclasses import dataclass, field

from affpddl.bt import tick
from affpddl.bt import model as bt
from affpddl.model import model as m
from affpddl.planner.regression import SearchLimit, SearchStats
from affpddl.planner.relevance import Dependency, RelevanceIndex, dependencies_of
from affpddl.model.state import CONTEXT, State, ground_atom, substitute, tuple_changes
from affpddl.semattach.interface import Backend
from affpddl.model.relations import builtin_relation


# ------------------------------------------------------------------ the tree --


@dataclass
class Cond:
    atom: m.Atom
    negated: bool
    uid: int
    link: int | None = None  # the upper-level condition this one stands for

    def __deepcopy__(self, memo) -> "Cond":  # the atom is immutable: share it
        return Cond(self.atom, self.negated, self.uid, self.link)


@dataclass
class Act:
    action: m.Action
    args: tuple[str, ...]
    uid: int
    link: int | None = None  # the upper-level action this one was brought down from

    def __deepcopy__(self, memo) -> "Act":  # the action model and the arguments are immutable: share them
        return Act(self.action, self.args, self.uid, self.link)

    @property
    def binding(self) -> dict[str, str]:
        return {p.name.lower(): a for p, a in zip(self.action.params, self.args)}

    @property
    def text(self) -> str:
        return f"({' '.join((self.action.name, *self.args))})"


@dataclass
class PPA:
    post: list[Cond]
    pre: list  # Cond | PPA
    action: Act
    brought_down: list[Act] = field(default_factory=list)
    alternatives: list["PPA"] = field(default_factory=list)  # for the same condition, tried in order after it


@dataclass
class Root:
    children: list  # Cond | PPA


@dataclass
class Trace:
    """One step of the reasoning, in the thesis's terms (affpddl explain)."""

    kind: str  # "expand", "reorder", "backtrack", "success", "fail"
    condition: str = ""
    tuples: list[str] = field(default_factory=list)
    changeable: list[str] = field(default_factory=list)
    unchangeable: list[str] = field(default_factory=list)
    relevant: list[str] = field(default_factory=list)
    rejected: list[str] = field(default_factory=list)
    chosen: str = ""
    dependent: list[str] = field(default_factory=list)
    brought_down: str = ""
    note: str = ""


@dataclass
class ExpansionResult:
    tree: bt.Tree | None
    plan: list[tuple[str, tuple[str, ...]]]
    trace: list[Trace]
    stats: SearchStats
    reason: str = ""
    search_tree: "Root | None" = None  # the tree found, as the search holds it (Expander.run ticks it)
    fallbacks: list[list[tuple[str, tuple[str, ...]]]] = field(default_factory=list)  # each kept alternative's plan

    @property
    def found(self) -> bool:
        return self.tree is not None


class _Failure(Exception):
    pass


class _TrialOver(Exception):
    """A trial of an alternative (`Expander.keep_alternatives`) used up its expansions."""


#: The actions kept per condition by default (the first and one alternative): `affpddl plan --alternatives N`.
DEFAULT_ALTERNATIVES = 2


class Expander:
    def __init__(self, domain: m.Domain, problem: m.Problem, backend: Backend, *,
                 max_expansions: int | None = None, timeout: float | None = None, max_ticks: int = 400,
                 initial: State | None = None, started: float | None = None,
                 alternatives: int = DEFAULT_ALTERNATIVES) -> None:
        """`timeout` (seconds) counts from `started` (a `time.monotonic()` reading), by default from now;
        `alternatives`: at most this many actions per condition in the tree (module docstring, 6)."""
        self.domain = domain
        self.problem = problem
        self.backend = backend
        self.index = RelevanceIndex(domain)
        self.objects: dict[str, tuple[str, ...]] = {**domain.constants, **problem.objects}
        self.types = {k.lower(): v for k, v in self.objects.items()}
        self.uids = itertools.count(1)
        self.stats = SearchStats()
        self.trace: list[Trace] = []
        self.max_expansions = max_expansions
        self.deadline = (time.monotonic() if started is None else started) + timeout if timeout else None
        self.timeout = timeout
        self.max_ticks = max_ticks
        self._changeable: dict[tuple, bool] = {}
        # the problem's initial state, or an observed one (re-expansion during execution)
        self.initial = initial if initial is not None else State(frozenset(problem.init))
        # per action, the evaluators its preconditions bind: told to the attachments while they answer for that
        # action's preconditions (a tool with both a flat end and a hook must not pass a push's conditions
        # through its hook), as the value (CONTEXT, "needs") of the state they are asked in
        self.needs: dict[str, str] = {
            a.name: ",".join(sorted({domain.attachments[x.predicate.lower()].evaluator
                                     for x in m.atoms_of(a.precondition) if x.predicate.lower() in domain.attachments}))
            for a in domain.actions}
        self._owners: dict[int, Act | None] = {}  # condition uid -> the action it is a precondition of
        if alternatives < 1:
            raise ValueError(f"alternatives must be at least 1, not {alternatives}")
        self.max_alternatives = alternatives
        # action uid -> (the condition it was inserted for, the alternatives ranked after it: (act, dependent))
        self._later: dict[int, tuple[Cond, list[tuple[Act, list[Cond]]]]] = {}
        self._trial_limit: int | None = None  # while an alternative is tried: the expansions it may reach
        self.condition_ids, self.action_ids = bt.leaf_ids(
            [p.name for p in domain.predicates.values()], [a.name for a in domain.actions]
        )
        # predicates that are exactly (?x d equality ?y): what an equality change realizes
        self.realizers: dict[str, m.Predicate] = {}
        for pred in domain.predicates.values():
            if len(pred.semantics) == 1 and pred.semantics[0].relation == "equality" and len(pred.params) == 2:
                t = pred.semantics[0]
                if t.entity.lower() == pred.params[0].name.lower() and str(t.params[0]).lower() == pred.params[1].name.lower():
                    self.realizers.setdefault(t.disposition.lower(), pred)

    # --------------------------------------------------------- evaluation --
    def holds(self, atom: m.Atom, state: State) -> bool:
        # The deadline, checked here too: one expansion may evaluate dozens of geometric predicates.
        if self.deadline is not None and time.monotonic() > self.deadline:
            raise SearchLimit(f"the time limit ({self.timeout:g} s) was reached", self.stats)
        att = self.domain.attachments.get(atom.predicate.lower())
        if att is not None:
            return self.backend.evaluate(att.evaluator, atom.args, state)
        return atom in state.facts

    def context(self, state: State, action: m.Action) -> State:
        """The state as told to an attachment answering for `action` (CONTEXT: what its preconditions bind)."""
        needs = self.needs.get(action.name)
        return state.with_values({(CONTEXT, "needs"): needs}) if needs else state

    def in_context(self, state: State, act: "Act | None") -> State:
        """The state to evaluate the preconditions of `act` in (None: no action's: the goal's)."""
        return state if act is None else self.context(state, act.action)

    def literal(self, cond: Cond, state: State) -> bool:
        return self.holds(cond.atom, state) != cond.negated

    def preconditions(self, act: Act) -> list[tuple[m.Atom, bool]]:
        out: list[tuple[m.Atom, bool]] = []

        def visit(c: m.Condition, positive: bool) -> None:
            if isinstance(c, m.Atom):
                out.append((ground_atom(c, act.binding), not positive))
            elif isinstance(c, m.Not):
                visit(c.part, not positive)
            elif isinstance(c, m.And) and positive:
                for p in c.parts:
                    visit(p, True)
            elif isinstance(c, m.Equal):
                pass  # decided at grounding: the planner grounds over distinct values only where it matters
            else:
                raise NotImplementedError(
                    f"action '{act.action.name}': the semantic planner reads conjunctions of literals as preconditions"
                )

        visit(act.action.precondition, True)
        return out

    def apply(self, act: Act, state: State) -> State:
        binding = act.binding
        facts = set(state.facts)
        for e in act.action.effects:
            if e.variables or e.condition != m.TRUTH:
                continue  # conditional effects are not part of the symbolic tool-use domains
            atom = ground_atom(e.atom, binding)
            if e.negated:
                facts.discard(atom)
        for e in act.action.effects:
            if not e.variables and e.condition == m.TRUTH and not e.negated:
                facts.add(ground_atom(e.atom, binding))
        return State(frozenset(facts), state.values).with_values(tuple_changes(act.action, binding))

    # ------------------------------------------------------------ ticking --
    def to_bt(self, node, nodes: dict[str, object], owner: "Act | None" = None) -> bt.Node:
        """The tree to tick; `owner`: the action whose preconditions the node's conditions are."""
        if isinstance(node, Root):
            return bt.Sequence([self.to_bt(c, nodes) for c in node.children], reactive=True, name="Goal")
        if isinstance(node, Cond):
            nodes[str(node.uid)] = node
            self._owners[node.uid] = owner
            pred = self.domain.predicate(node.atom.predicate)
            ports = tuple(zip(bt.port_names([p.name for p in pred.params]), node.atom.args))
            leaf = bt.Condition(self.condition_ids[pred.name], ports, str(node.uid))
            return bt.Inverter(leaf) if node.negated else leaf
        if isinstance(node, Act):
            nodes[str(node.uid)] = node
            ports = tuple(zip(bt.port_names([p.name for p in node.action.params]), node.args))
            return bt.Action(self.action_ids[node.action.name], ports, str(node.uid))
        assert isinstance(node, PPA)
        return bt.ppa(
            [self.to_bt(c, nodes, owner) for c in node.post],  # the conditions it stands for: the owner's
            [self.to_bt(c, nodes, node.action) for c in node.pre],
            self.to_bt(node.action, nodes),
            brought_down=[self.to_bt(a, nodes) for a in node.brought_down],
            alternatives=[([self.to_bt(c, nodes, owner) for c in alt.post],
                           [self.to_bt(c, nodes, alt.action) for c in alt.pre],
                           self.to_bt(alt.action, nodes)) for alt in node.alternatives],
        )

    def run(self, root: Root, engine=None, fail: frozenset[tuple[str, tuple[str, ...]]] = frozenset(), **options):
        """Tick the tree from the initial state: (status, executed acts, evaluations, final state).

        `engine` has `tick.run`'s signature (by default `tick.run`; e.g.
        `btcpp.run_in_btcpp` to tick it in BT.CPP itself), `options` are passed
        on to it; the tree has the emitted tree's shape, every leaf linked.
        The ground actions in `fail` ((name, args)) fail (FAILURE) wherever they run."""
        nodes: dict[str, object] = {}
        tree = bt.Tree(self.to_bt(root, nodes))
        evaluations: list[tuple[int, bool, int]] = []  # (cond uid, literal value, actions done so far)
        executed: list[Act] = []

        def condition_fn(leaf, state):
            cond = nodes[leaf.link]
            value = self.holds(cond.atom, self.in_context(state, self._owners.get(cond.uid)))
            evaluations.append((cond.uid, value != cond.negated, len(executed)))
            return value

        def action_fn(leaf, state):
            act = nodes[leaf.link]
            if fail and (act.action.name, act.args) in fail:
                return None
            told = self.in_context(state, act)
            if not all(self.holds(a, told) != neg for a, neg in self.preconditions(act)):
                return None
            executed.append(act)
            return self.apply(act, state)

        outcome = (engine or tick.run)(tree, condition_fn, action_fn, self.initial, self.max_ticks, **options)
        return outcome.status.name, executed, evaluations, outcome.trace[-1].state if outcome.trace else self.initial

    # ----------------------------------------------------------- the tree --
    @staticmethod
    def parent_of(root: Root, uid: int):
        """(the list holding the node with `uid`, its index, the PPA owning that list or None)."""
        stack: list[tuple[list, PPA | None]] = [(root.children, None)]
        while stack:
            items, owner = stack.pop()
            for i, node in enumerate(items):
                if isinstance(node, Cond) and node.uid == uid:
                    return items, i, owner
                if isinstance(node, PPA):
                    stack.append((node.pre, node))
        return None

    @staticmethod
    def post_uids(root: Root) -> set[int]:
        out: set[int] = set()
        stack = list(root.children)
        while stack:
            node = stack.pop()
            if isinstance(node, PPA):
                out.update(c.uid for c in node.post)
                stack.extend(node.pre)
        return out

    @staticmethod
    def ancestors(root: Root, uid: int) -> list[tuple[m.Atom, str]]:
        """(condition, action) of the PPAs on the way from the root to the node `uid`."""

        def walk(items, path):
            for node in items:
                if isinstance(node, Cond) and node.uid == uid:
                    return path
                if isinstance(node, PPA):
                    found = walk(node.pre, path + [(node.post[0].atom, node.action.text)])
                    if found is not None:
                        return found
            return None

        return walk(root.children, []) or []

    @staticmethod
    def subtree_of(items: list, act_uid: int) -> int | None:
        """The index of the child of `items` whose subtree runs the action `act_uid`."""

        def contains(node) -> bool:
            if isinstance(node, PPA):
                if node.action.uid == act_uid or any(a.uid == act_uid for a in node.brought_down):
                    return True
                return any(contains(p) for p in node.pre)
            return False

        for i, node in enumerate(items):
            if contains(node):
                return i
        return None

    # ------------------------------------------------------------- search --
    def solve(self) -> ExpansionResult:
        goal = self.goal_conditions()
        root = Root([Cond(a, neg, next(self.uids)) for a, neg in goal])
        try:
            found = self.search(root, depth=0)
        except SearchLimit:
            raise
        if found is None:
            reason = self.failure_reason()
            self.trace.append(Trace("fail", note=reason))
            return ExpansionResult(None, [], self.trace, self.stats, reason)
        status, executed, _, _ = self.run(found)
        self.trace.append(Trace("success", note=" ".join(a.text for a in executed)))
        fallbacks = self.keep_alternatives(found, executed)
        return ExpansionResult(self.emit(found), [(a.action.name, a.args) for a in executed], self.trace, self.stats,
                               search_tree=found, fallbacks=fallbacks)

    def goal_conditions(self) -> list[tuple[m.Atom, bool]]:
        out: list[tuple[m.Atom, bool]] = []

        def visit(c, positive):
            if isinstance(c, m.Atom):
                out.append((c, not positive))
            elif isinstance(c, m.Not):
                visit(c.part, not positive)
            elif isinstance(c, m.And) and positive:
                for p in c.parts:
                    visit(p, True)
            else:
                raise NotImplementedError("the semantic planner reads goals that are conjunctions of literals")

        visit(self.problem.goal, True)
        return out

    def check_limits(self) -> None:
        if self._trial_limit is not None and self.stats.expanded >= self._trial_limit:
            raise _TrialOver()
        if self.max_expansions is not None and self.stats.expanded >= self.max_expansions:
            raise SearchLimit(f"the expansion limit ({self.max_expansions}) was reached", self.stats)
        if self.deadline is not None and time.monotonic() > self.deadline:
            raise SearchLimit(f"the time limit ({self.timeout:g} s) was reached", self.stats)

    def search(self, root: Root, depth: int) -> Root | None:
        status, executed, evaluations, _ = self.run(root)
        if status == "SUCCESS":
            return root
        if depth > 24 or status != "FAILURE":
            self.trace.append(Trace("backtrack", note="the tree does not finish (it runs in a cycle)" if status != "FAILURE" else "too deep"))
            return None
        posts = self.post_uids(root)
        culprit = next((uid for uid, value, _ in reversed(evaluations) if not value and uid not in posts), None)
        if culprit is None:
            self.trace.append(Trace("backtrack", note="an action failed although its conditions held"))
            return None
        for alternative in self.alternatives(root, culprit, evaluations, executed):
            self.check_limits()
            found = self.search(alternative, depth + 1)
            if found is not None:
                return found
        return None

    def alternatives(self, root: Root, culprit: int, evaluations, executed: list[Act]):
        where = self.parent_of(root, culprit)
        items, index, owner = where
        cond: Cond = items[index]
        # Conflict: the condition held, then an action of a later sibling's subtree made it false.
        held_before = [done for uid, value, done in evaluations if uid == culprit and value]
        if held_before:
            for act in executed[held_before[0]:]:
                j = self.subtree_of(items, act.uid)
                if j is not None and j > index:
                    new = copy.deepcopy(root)
                    new_items, new_index, _ = self.parent_of(new, culprit)
                    moved = new_items.pop(j)
                    new_items.insert(new_index, moved)
                    self.trace.append(Trace(
                        "reorder", condition=_literal(cond),
                        note=f"{act.text} made {_literal(cond)} false after it held: its subtree moves before it",
                    ))
                    yield new
                    break
        state = self.state_before(root, culprit, evaluations, executed)
        above = {(atom, text) for atom, text in self.ancestors(root, culprit)}
        yield from self.expand(root, cond, items, index, owner, state, above)

    def state_before(self, root: Root, culprit: int, evaluations, executed: list[Act]) -> State:
        done = next(d for uid, v, d in reversed(evaluations) if uid == culprit)
        state = self.initial
        for act in executed[:done]:
            state = self.apply(act, state)
        return state

    # ------------------------------------------------------- alternatives --
    def keep_alternatives(self, root: Root, executed: list[Act]) -> list[list[tuple[str, tuple[str, ...]]]]:
        """Module docstring, 6: add to the PPAs of the found tree `root` (in place) the alternatives the search
        verifies; the fallback plan of each one kept, in order."""
        if self.max_alternatives <= 1:
            return []
        plan = [(a.action.name, a.args) for a in executed]
        budget = max(self.stats.expanded, 1)  # all the trials together expand at most what the search did
        fallbacks: list[list[tuple[str, tuple[str, ...]]]] = []
        for ppa in self.main_line(root):
            cond, later = self._later.get(ppa.action.uid, (None, []))
            for act, dependent in later:
                if 1 + len(ppa.alternatives) >= self.max_alternatives:
                    break
                before = self.stats.expanded
                try:
                    kept = self.try_alternative(root, ppa, cond, act, dependent, plan, budget)
                    budget = max(budget - (self.stats.expanded - before), 0)
                except SearchLimit:
                    self.trace.append(Trace("alternative", condition=_literal(cond), chosen=act.text,
                                            note="not tried: a limit was reached"))
                    return fallbacks
                if kept is not None:
                    fallbacks.append(kept)
        return fallbacks

    @staticmethod
    def main_line(root: Root) -> list[PPA]:
        """The PPAs of the tree, top down, outside alternatives."""
        out: list[PPA] = []
        queue = [n for n in root.children if isinstance(n, PPA)]
        while queue:
            node = queue.pop(0)
            out.append(node)
            queue.extend(n for n in node.pre if isinstance(n, PPA))
        return out

    @staticmethod
    def _place(root: Root, act_uid: int) -> tuple[list, int, PPA]:
        """(the list holding the main-line PPA of the action `act_uid`, its index, the PPA)."""
        stack: list[list] = [root.children]
        while stack:
            items = stack.pop()
            for i, node in enumerate(items):
                if isinstance(node, PPA):
                    if node.action.uid == act_uid:
                        return items, i, node
                    stack.append(node.pre)
        raise KeyError(act_uid)

    def try_alternative(self, root: Root, ppa: PPA, cond: Cond, act: Act, dependent: list[Cond],
                        plan: list, budget: int) -> list[tuple[str, tuple[str, ...]]] | None:
        """Try `act` as an alternative of `ppa` (for `cond`): kept in `ppa.alternatives` when verified (module
        docstring, 6), with its fallback plan returned; else None.  One "alternative" step in the trace."""
        mark = len(self.trace)
        trial = copy.deepcopy(root)
        for node in self.main_line(trial):
            node.alternatives = []  # the search walks main lines only
        items, i, _ = self._place(trial, ppa.action.uid)
        items[i] = Cond(cond.atom, cond.negated, cond.uid, cond.link)
        self._trial_limit = self.stats.expanded + budget
        try:
            found = self.search(self.insert(trial, cond, i, None, act, dependent, Trace("expand")), depth=0)
        except _TrialOver:
            found = None
        finally:
            self._trial_limit = None
            del self.trace[mark:]

        def verdict(note: str) -> None:
            self.trace.append(Trace("alternative", condition=_literal(cond), chosen=act.text, note=note))

        if found is None:
            verdict(f"not kept: no tree with it reaches the goal (within {budget} expansions)")
            return None
        alt = self._place(found, act.uid)[2]
        if [(a.action.name, a.args) for a in alt.brought_down] != [(a.action.name, a.args) for a in ppa.brought_down]:
            verdict("not kept: it brings down other actions than " + ppa.action.text)
            return None
        ppa.alternatives.append(alt)
        status, executed, _, _ = self.run(root)
        if status != "SUCCESS" or [(a.action.name, a.args) for a in executed] != plan:
            ppa.alternatives.pop()
            verdict("not kept: with it the tree would not run the plan found")
            return None
        # the first action fails wherever it would run: an alternative that runs it again is none
        status, executed, _, _ = self.run(root, fail=frozenset({(ppa.action.action.name, ppa.action.args)}))
        if status != "SUCCESS":
            ppa.alternatives.pop()
            verdict(f"not kept: when {ppa.action.text} fails, the tree does not reach the goal through it")
            return None
        verdict(f"kept after {ppa.action.text}: when that fails, the tree runs {' '.join(a.text for a in executed)}")
        return [(a.action.name, a.args) for a in executed]

    # ---------------------------------------------------------- expansion --
    def expand(self, root: Root, cond: Cond, items: list, index: int, owner: PPA | None, state: State,
               above: set[tuple[m.Atom, str]] = frozenset()):
        self.stats.expanded += 1
        pred = self.domain.predicate(cond.atom.predicate)
        deps = dependencies_of(pred, cond.atom.args)
        step = Trace("expand", condition=_literal(cond),
                     tuples=[f"({' '.join(d.entity)} {d.disposition} {d.relation}{''.join(' ' + str(p) for p in d.params)})"
                             for d in deps if not d.plain])
        candidates = []
        seen: set[tuple[str, tuple]] = set()
        for dep in deps:
            relevant = self.index.relevant(dep, self.types)
            label = f"{dep.disposition} of {' '.join(dep.entity)}"
            if not relevant:
                if not dep.plain or dep.disposition.lower() in self.index.changes:
                    why = "static" if self.index.lattice.is_static(dep.disposition) else "no action changes it"
                    step.unchangeable.append(f"{label} ({why})")
                continue
            step.changeable.append(label)
            for rel in relevant:
                for act in self.refine(rel, dep, cond, state, step):
                    key = (act.action.name, act.args)
                    if key in seen:
                        continue
                    seen.add(key)
                    candidates.append((rel, act))
        siblings = [s for i, s in enumerate(items) if i != index and isinstance(s, Cond)]
        context = owner.action if owner is not None else None  # cond and its siblings are its preconditions
        accepted: list[tuple[int, int, Act, list[Cond]]] = []
        for rel, act in candidates:
            if (cond.atom, act.text) in above:
                step.rejected.append(f"{act.text}: it is already expanded for {_literal(cond)} above (a cycle)")
                continue
            after = self.in_context(self.apply(act, state), context)
            if self.literal(cond, after) is False:
                step.rejected.append(f"{act.text}: {_literal(cond)} would still be false after it")
                continue
            dependent = [s for s in siblings if self.shares(act, s)]
            broken = [s for s in dependent if not self.literal(s, after)]
            if broken:
                step.rejected.append(
                    f"{act.text}: the dependent {', '.join(_literal(s) for s in broken)} would be false after it"
                )
                continue
            told = self.in_context(state, act)
            unmet = [(atom, neg) for atom, neg in self.preconditions(act) if self.holds(atom, told) == neg]
            stuck = next((atom for atom, neg in unmet if not self.changeable(atom)), None)
            if stuck is not None:
                step.rejected.append(f"{act.text}: its precondition {stuck} is false and no action can change it")
                continue
            step.relevant.append(f"{act.text}: {rel.why}")
            accepted.append((len(unmet), len(accepted), act, dependent))
        # Alternatives whose own preconditions already hold first; then the order of relevance.
        ranked = [(act, dependent) for _, _, act, dependent in sorted(accepted, key=lambda a: (a[0], a[1]))]
        for j, (act, dependent) in enumerate(ranked):
            self._later[act.uid] = (cond, ranked[j + 1:])
            yield self.insert(root, cond, index, owner, act, dependent, step)
        self.trace.append(Trace("exhausted", condition=_literal(cond), unchangeable=step.unchangeable,
                                rejected=step.rejected, changeable=step.changeable))

    def refine(self, rel, dep: Dependency, cond: Cond, state: State, step: Trace):
        """Ground a relevant action: fixed, equality-given, sampled, then enumerated parameters."""
        action = rel.action
        fixed = {k.lower(): v for k, v in rel.binding}
        value_param = None
        change = rel.change
        if not change.plain and change.relation == "equality" and change.params and isinstance(change.params[0], str) \
                and change.params[0].startswith("?"):
            value_param = change.params[0].lower()
        choices: dict[str, list[str]] = {}
        if value_param is not None and value_param not in fixed:
            if dep.relation == "equality" and dep.params:
                choices[value_param] = [str(dep.params[0])]
            elif builtin_relation(dep.relation) is None:
                att = self.domain.attachments.get(dep.relation.lower())
                if att is None:
                    step.rejected.append(f"{action.name}: relation '{dep.relation}' has no sampler to ground {value_param}")
                    return
                # the sampler grounds this action: told which (a push moves a body only away from the robot)
                values = self.backend.sample(att.evaluator, dep.entity[0], tuple(dep.params),
                                             self.context(state, action))
                choices[value_param] = [str(v) for v in values]
                step.relevant.append(
                    f"{dep.relation} grounds {value_param} of {action.name}: {', '.join(map(str, values)) or 'no candidate'}"
                )
        params = [p for p in action.params if p.name.lower() not in fixed]
        pools = []
        for p in params:
            if p.name.lower() in choices:
                pools.append(choices[p.name.lower()])
            else:
                pools.append([name for name, types in self.objects.items() if self.domain.types.is_subtype(types, p.types)])
        for combo in itertools.product(*pools):
            binding = dict(fixed)
            binding.update({p.name.lower(): v for p, v in zip(params, combo)})
            args = tuple(binding[p.name.lower()] for p in action.params)
            yield Act(action, args, next(self.uids))

    def changeable(self, atom: m.Atom) -> bool:
        """Some action can change a disposition the atom depends on."""
        key = (atom.predicate.lower(), atom.args)
        if key not in self._changeable:
            pred = self.domain.predicate(atom.predicate)
            self._changeable[key] = any(self.index.relevant(dep, self.types) for dep in dependencies_of(pred, atom.args))
        return self._changeable[key]

    def shares(self, act: Act, sibling: Cond) -> bool:
        """The sibling depends on a disposition the action changes (thesis §4.4.3)."""
        pred = self.domain.predicate(sibling.atom.predicate)
        for dep in dependencies_of(pred, sibling.atom.args):
            for rel in self.index.relevant(dep, self.types):
                if rel.action is act.action and all(act.binding.get(k.lower()) == v for k, v in rel.binding):
                    return True
        return False

    def insert(self, root: Root, cond: Cond, index: int, owner: PPA | None, act: Act, dependent: list[Cond], step: Trace) -> Root:
        new = copy.deepcopy(root)
        items, i, new_owner = self.parent_of(new, cond.uid)
        post = [Cond(cond.atom, cond.negated, next(self.uids))]
        post += [Cond(s.atom, s.negated, next(self.uids), link=s.uid) for s in dependent]
        realized = self.realization(act)
        if realized is not None and all(c.atom != realized for c in post):
            post.append(Cond(realized, False, next(self.uids)))
        pre = [Cond(a, neg, next(self.uids)) for a, neg in self.preconditions(act)]
        brought = []
        if new_owner is not None and self.unknown_effect_on(act, new_owner.action):
            parent = new_owner.action
            brought.append(Act(parent.action, parent.args, next(self.uids), link=parent.uid))
        items[i] = PPA(post, pre, act, brought)
        chosen = copy.copy(step)
        chosen.chosen = act.text
        chosen.dependent = [_literal(s) for s in dependent]
        chosen.brought_down = brought[0].text if brought else ""
        self.trace.append(chosen)
        return new

    def realization(self, act: Act) -> m.Atom | None:
        """The predicate that states what an equality change of the action realizes (objectAtPose)."""
        for t in act.action.semantics:
            pred = self.realizers.get(t.disposition.lower())
            if pred is not None and t.relation == "equality":
                return m.Atom(pred.name, (substitute(t.entity, act.binding), substitute(t.params[0], act.binding)))
        return None

    def unknown_effect_on(self, act: Act, parent: Act) -> bool:
        """The action changes an entity of the parent action in a way that is not one value."""
        for t in act.action.semantics:
            if builtin_relation(t.relation) is not None and builtin_relation(t.relation).name in ("affinh", "unknown"):
                if substitute(t.entity, act.binding) in parent.args:
                    return True
        return False

    def failure_reason(self) -> str:
        """Why the search found no tree: the last condition whose every alternative failed (the goal's, for a
        search that ran out), with each alternative's reason: those rejected outright, and for each one tried,
        the condition below it that could not be achieved, with that condition's own rejections."""
        expands = [t for t in self.trace if t.kind == "exhausted"]
        if not expands:
            return "every alternative was tried"
        last = expands[-1]
        end = max(i for i, t in enumerate(self.trace) if t is last)
        tried = [(i, t.chosen) for i, t in enumerate(self.trace[:end])
                 if t.kind == "expand" and t.chosen and t.condition == last.condition]
        parts = [f"{last.condition} could not be achieved"]
        if last.unchangeable:
            parts.append("unchangeable: " + "; ".join(last.unchangeable))
        reasons = []
        for k, (start, chosen) in enumerate(tried):
            stop = tried[k + 1][0] if k + 1 < len(tried) else end
            below = [t for t in self.trace[start + 1:stop] if t.kind == "exhausted"]
            if below:
                sub = below[-1]
                why = f"{sub.condition} could not be achieved"
                if sub.rejected:
                    why += " (" + "; ".join(sub.rejected) + ")"
                elif sub.unchangeable:
                    why += " (unchangeable: " + "; ".join(sub.unchangeable) + ")"
                reasons.append(f"{chosen}: {why}")
            else:
                reasons.append(f"{chosen}: its tree was given up")
        if reasons:
            parts.append("tried: " + "; ".join(reasons))
        if last.rejected:
            parts.append("rejected: " + "; ".join(last.rejected))
        if not last.rejected and not last.changeable:
            parts.append("no action changes what it depends on")
        return ". ".join(parts)

    # ------------------------------------------------------------- output --
    def emit(self, root: Root) -> bt.Tree:
        """The tree for output: symbolic links only where a node stands for another."""
        linked: set[int] = set()
        stack = list(root.children)
        while stack:
            node = stack.pop()
            if isinstance(node, PPA):
                linked.update(c.link for c in node.post if c.link is not None)
                linked.update(a.link for a in node.brought_down if a.link is not None)
                stack.extend(node.pre)
                stack.extend(node.alternatives)

        numbers: dict[int, int] = {}  # links are numbered 1, 2, ... in the order they are written

        def number(uid: int | None) -> str | None:
            if uid is None:
                return None
            return str(numbers.setdefault(uid, len(numbers) + 1))

        def conv(node) -> bt.Node:
            if isinstance(node, Root):
                return bt.Sequence([conv(c) for c in node.children], reactive=True, name="Goal")
            if isinstance(node, (Cond, Act)):
                link = number(node.link if node.link is not None else (node.uid if node.uid in linked else None))
                if isinstance(node, Cond):
                    pred = self.domain.predicate(node.atom.predicate)
                    ports = tuple(zip(bt.port_names([p.name for p in pred.params]), node.atom.args))
                    leaf = bt.Condition(self.condition_ids[pred.name], ports, link)
                    return bt.Inverter(leaf) if node.negated else leaf
                ports = tuple(zip(bt.port_names([p.name for p in node.action.params]), node.args))
                return bt.Action(self.action_ids[node.action.name], ports, link)
            # converted in the order they are written, so that links are numbered so
            post = [conv(c) for c in node.post]
            alt_posts = [[conv(c) for c in alt.post] for alt in node.alternatives]
            pre, action = [conv(c) for c in node.pre], conv(node.action)
            alt_chains = [([conv(c) for c in alt.pre], conv(alt.action)) for alt in node.alternatives]
            return bt.ppa(post, pre, action, brought_down=[conv(a) for a in node.brought_down],
                          alternatives=[(p, c, a) for p, (c, a) in zip(alt_posts, alt_chains)])

        return bt.Tree(conv(root))


def _literal(cond: Cond) -> str:
    return f"(not {cond.atom})" if cond.negated else str(cond.atom)
