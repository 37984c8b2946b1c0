"""The compile pass: AST -> checked model, every fault a positioned diagnostic.

It resolves names case-insensitively, checks every atom's arity and argument
types, the type and property hierarchies, the RelationTuples of predicates and
actions, the attachment bindings, and (for a problem) the scene against the
objects that need geometry.  It goes on after an error so that one run reports
every independent fault; the caller decides what to do when there are errors.
"""

from __future__ import annotations

from typing import Iterable

from affpddl.diagnostics import Diagnostics, Span, closest, did_you_mean
from affpddl.grammar import ast
from affpddl.model import model as m
from affpddl.model import requirements as req
from affpddl.model.relations import BUILTIN_RELATIONS, builtin_relation
from affpddl.model.scene import compile_scene
from affpddl.model.registry import EVALUATORS, PREDICATE, RELATION, python_reference_error


class _Scope:
    """Variables in scope: lower-case name -> Parameter, innermost last."""

    def __init__(self, params: Iterable[m.Parameter] = (), parent: "_Scope | None" = None) -> None:
        self.vars = dict(parent.vars) if parent else {}
        for p in params:
            self.vars[p.name.lower()] = p

    def push(self, params: Iterable[m.Parameter]) -> "_Scope":
        return _Scope(params, self)


class _Compiler:
    """What domain and problem compilation share: names, types, formulas."""

    def __init__(self, diagnostics: Diagnostics) -> None:
        self.d = diagnostics
        self.types = m.TypeHierarchy({m.OBJECT: m.Type(m.OBJECT, ())})
        self.predicates: dict[str, m.Predicate] = {}
        self.functions: dict[str, m.Function] = {}
        self.objects: dict[str, tuple[str, ...]] = {}  # lower-case -> types (constants, and objects in a problem)
        self.object_names: dict[str, str] = {}  # lower-case -> declared spelling
        self.used: dict[str, Span] = {}  # requirement -> first place it is needed
        self.object_word = "constant"

    # ----------------------------------------------------------- features --
    def use(self, flag: str, span: Span) -> None:
        self.used.setdefault(flag, span)

    def warn_undeclared(self, declared: frozenset[str]) -> None:
        for flag, span in self.used.items():
            if flag not in declared and flag != ":strips":
                self.d.warning(span, f"requirement {flag} is used but not declared")

    def compile_requirements(self, idents: Iterable[ast.Ident]) -> tuple[str, ...]:
        out = []
        for ident in idents:
            flag = ident.key
            if flag not in req.KNOWN:
                self.d.error(ident.span, f"unknown requirement '{ident.text}'{did_you_mean(flag, req.KNOWN)}")
            elif flag not in out:
                out.append(flag)
        return tuple(out)

    # -------------------------------------------------------------- types --
    def type_names(self, idents: tuple[ast.Ident, ...]) -> tuple[str, ...]:
        """Resolve the types of a typed-list entry; () means object."""
        if not idents:
            return (m.OBJECT,)
        out = []
        for ident in idents:
            if ident.key in self.types.types:
                out.append(self.types.canonical(ident.text))
            else:
                hint = did_you_mean(ident.text, (t.name for t in self.types.types.values()))
                self.d.error(ident.span, f"undeclared type '{ident.text}'{hint}")
                out.append(m.OBJECT)
        if len(idents) > 1 or idents[0].key != m.OBJECT:
            self.use(":typing", idents[0].span)
        return tuple(out)

    def parameters(self, entries: tuple[ast.TypedName, ...], where: str, *, unique: bool = True) -> tuple[m.Parameter, ...]:
        out: list[m.Parameter] = []
        seen: dict[str, ast.TypedName] = {}
        for entry in entries:
            key = entry.name.key
            if unique and key in seen:
                self.d.error(entry.name.span, f"parameter {entry.name.text} of {where} is declared twice")
            seen[key] = entry
            out.append(m.Parameter(entry.name.text, self.type_names(entry.types), entry.span))
        return tuple(out)

    # -------------------------------------------------------------- terms --
    def term(self, ident: ast.Ident, scope: _Scope, where: str) -> tuple[str, tuple[str, ...]]:
        """A term's canonical spelling and types; reports unbound variables and unknown objects."""
        if ident.is_variable:
            p = scope.vars.get(ident.key)
            if p is None:
                hint = did_you_mean(ident.text, (v.name for v in scope.vars.values()))
                self.d.error(ident.span, f"unbound variable {ident.text} in {where}{hint}")
                return ident.text, ()
            return p.name, p.types
        key = ident.key
        if key in self.objects:
            return self.object_names[key], self.objects[key]
        hint = did_you_mean(ident.text, self.object_names.values())
        self.d.error(ident.span, f"undeclared {self.object_word} '{ident.text}'{hint}")
        return ident.text, ()

    def check_argument(self, ident: ast.Ident, types: tuple[str, ...], param: m.Parameter, what: str, index: int) -> None:
        """Report an argument whose type does not fit; `types` is () for a term already reported."""
        if not types or self.types.is_subtype(types, param.types):
            return
        wanted = " or ".join(param.types)
        got = " or ".join(types)
        if ident.is_variable and self.types.overlaps(types, param.types):
            self.d.warning(ident.span, f"argument {index} of {what} is of type '{wanted}', but {ident.text} is of type '{got}' and may not be one")
        else:
            self.d.error(ident.span, f"argument {index} of {what} must be of type '{wanted}', but '{ident.text}' is of type '{got}'")

    # ----------------------------------------------------------- formulas --
    def atom(self, node: ast.Atom, scope: _Scope, where: str) -> m.Atom:
        pred = self.predicates.get(node.predicate.key)
        args: list[str] = []
        resolved = [self.term(arg, scope, where) for arg in node.args]
        if pred is None:
            hint = did_you_mean(node.predicate.text, (p.name for p in self.predicates.values()))
            self.d.error(node.predicate.span, f"undeclared predicate '{node.predicate.text}'{hint}")
            return m.Atom(node.predicate.text, tuple(name for name, _ in resolved), node.span)
        if len(node.args) != len(pred.params):
            self.d.error(
                node.span,
                f"predicate '{pred.name}' takes {_count(len(pred.params), 'argument')}, but {len(node.args)} "
                f"{'is' if len(node.args) == 1 else 'are'} given",
            )
        for index, (arg, (name, types)) in enumerate(zip(node.args, resolved), 1):
            if index <= len(pred.params):
                self.check_argument(arg, types, pred.params[index - 1], f"'{pred.name}'", index)
            args.append(name)
        return m.Atom(pred.name, tuple(args), node.span)

    def condition(self, node: ast.Formula, scope: _Scope, where: str) -> m.Condition:
        if isinstance(node, ast.Atom):
            return self.atom(node, scope, where)
        if isinstance(node, ast.And):
            return m.And(tuple(self.condition(p, scope, where) for p in node.parts), node.span)
        if isinstance(node, ast.Not):
            if isinstance(node.part, ast.Equal):
                pass
            elif isinstance(node.part, ast.Atom):
                self.use(":negative-preconditions", node.span)
            else:
                self.use(":disjunctive-preconditions", node.span)
            return m.Not(self.condition(node.part, scope, where), node.span)
        if isinstance(node, ast.Or):
            self.use(":disjunctive-preconditions", node.span)
            return m.Or(tuple(self.condition(p, scope, where) for p in node.parts), node.span)
        if isinstance(node, ast.Imply):
            self.use(":disjunctive-preconditions", node.span)
            return m.Imply(self.condition(node.condition, scope, where), self.condition(node.consequence, scope, where), node.span)
        if isinstance(node, (ast.Exists, ast.Forall)):
            exists = isinstance(node, ast.Exists)
            self.use(":existential-preconditions" if exists else ":universal-preconditions", node.span)
            params = self.parameters(node.variables, f"'{'exists' if exists else 'forall'}'")
            body = self.condition(node.body, scope.push(params), where)
            return (m.Exists if exists else m.Forall)(params, body, node.span)
        if isinstance(node, ast.Equal):
            self.use(":equality", node.span)
            left, _ = self.term(node.left, scope, where)
            right, _ = self.term(node.right, scope, where)
            return m.Equal(left, right, node.span)
        raise TypeError(f"unknown formula node {node!r}")

    def function_term(self, node: ast.FunctionTerm, scope: _Scope, where: str) -> m.FunctionTerm:
        fn = self.functions.get(node.name.key)
        args = tuple(self.term(a, scope, where) for a in node.args)
        if fn is None:
            pool = (f.name for f in self.functions.values())
            hint = did_you_mean(node.name.text, pool) or "; declare it in the domain's (:functions ...)"
            self.d.error(node.name.span, f"undeclared function '{node.name.text}'{hint}")
            return m.FunctionTerm(node.name.text, tuple(a for a, _ in args), node.span)
        if len(args) != len(fn.params):
            self.d.error(node.span, f"function '{fn.name}' takes {_count(len(fn.params), 'argument')}, but {len(args)} given")
        for index, (arg, (_, types)) in enumerate(zip(node.args, args), 1):
            if index <= len(fn.params):
                self.check_argument(arg, types, fn.params[index - 1], f"'{fn.name}'", index)
        return m.FunctionTerm(fn.name, tuple(a for a, _ in args), node.span)

    # ------------------------------------------------------------ objects --
    def declare_objects(self, entries: tuple[ast.TypedName, ...], word: str) -> dict[str, tuple[str, ...]]:
        declared: dict[str, tuple[str, ...]] = {}
        for entry in entries:
            key = entry.name.key
            types = self.type_names(entry.types)
            if key in self.objects:
                before = self.objects[key]
                if set(before) == set(types):
                    self.d.warning(entry.name.span, f"{word} '{entry.name.text}' is declared twice")
                    continue
                self.d.error(
                    entry.name.span,
                    f"{word} '{entry.name.text}' is declared again with type '{' or '.join(types)}' "
                    f"(it was a '{' or '.join(before)}')",
                )
                continue
            self.objects[key] = types
            self.object_names[key] = entry.name.text
            declared[entry.name.text] = types
        return declared


class DomainCompiler(_Compiler):
    def __init__(self, domain: ast.Domain, diagnostics: Diagnostics) -> None:
        super().__init__(diagnostics)
        self.ast = domain
        self.properties: dict[str, m.Property] = {}
        self.relations: dict[str, str] = {}  # lower-case -> declared spelling

    def run(self) -> m.Domain:
        a = self.ast
        requirements = self.compile_requirements(a.requirements)
        self.compile_types(a.types)
        constants = self.declare_objects(a.constants, "constant")
        self.compile_properties(a.properties)
        self.compile_relations(a.relations)
        for decl in a.predicates:
            self.declare_predicate(decl)
        for decl in a.functions:
            self.declare_function(decl)
        for decl in a.predicates:  # semantics may name constants and properties declared anywhere
            self.predicate_semantics(decl)
        attachments = self.compile_attachments(a.attachments)
        actions = self.compile_actions(a.actions)
        self.check_relation_arities(attachments, actions)
        self.warn_undeclared(req.closure(requirements) | {":strips"})
        return m.Domain(
            name=a.name.text,
            requirements=requirements,
            types=self.types,
            constants=constants,
            predicates=self.predicates,
            functions=self.functions,
            actions=actions,
            properties=self.properties,
            relations=tuple(self.relations.values()),
            attachments=attachments,
            used_requirements=frozenset(self.used),
            span=a.span,
        )

    # -------------------------------------------------------------- types --
    def compile_types(self, entries: tuple[ast.TypedName, ...]) -> None:
        types = self.types.types
        declared_at: dict[str, ast.TypedName] = {}
        # A supertype that is not declared is declared by its use, as PDDL has it (a subtype of object), unless
        # it is a near miss of a declared type: then it is a misspelling, reported where it is written, and
        # the declared type is taken in its place (so that nothing else reports it again).
        declared = {e.name.key: e.name.text for e in entries} | {k: t.name for k, t in types.items()}
        misspelt: dict[str, str] = {}
        for entry in entries:
            for parent in entry.types:
                if parent.key in declared or parent.key in types or parent.key in misspelt:
                    continue
                match = closest(parent.text, [n for k, n in declared.items() if k != entry.name.key])
                if match is not None:
                    self.d.error(parent.span, f"undeclared type '{parent.text}'; did you mean '{match}'?")
                    misspelt[parent.key] = match
                else:
                    types[parent.key] = m.Type(parent.text, (m.OBJECT,), parent.span)
        for entry in entries:
            key = entry.name.key
            if key == m.OBJECT:
                if entry.types:
                    self.d.error(entry.name.span, "'object' is the root type and has no supertype")
                continue
            parents = tuple(dict.fromkeys(misspelt.get(p.key, p.text) for p in entry.types)) or (m.OBJECT,)
            if key in declared_at:
                old = types[key]
                if {p.lower() for p in parents} <= {p.lower() for p in old.parents}:
                    self.d.warning(entry.name.span, f"type '{entry.name.text}' is declared twice")
                    continue
                merged = tuple(p for p in old.parents if p.lower() != m.OBJECT) + tuple(
                    p for p in parents if p.lower() not in {q.lower() for q in old.parents}
                )
                types[key] = m.Type(old.name, merged or (m.OBJECT,), old.span)
                continue
            declared_at[key] = entry
            types[key] = m.Type(entry.name.text, parents, entry.name.span)
            self.use(":typing", entry.name.span)
        # canonical spelling of parents, then cycles
        for key, t in list(types.items()):
            types[key] = m.Type(t.name, tuple(types[p.lower()].name for p in t.parents), t.span)
        for key in types:
            cycle = _find_cycle(key, lambda k: [p.lower() for p in types[k].parents])
            if cycle and cycle[0] == key:
                t = types[key]
                names = " -> ".join(types[c].name for c in cycle + [key])
                self.d.error(t.span or self.ast.name.span, f"type '{t.name}' is its own supertype ({names})")
                types[key] = m.Type(t.name, (m.OBJECT,), t.span)
        self.types._ancestors.clear()

    # --------------------------------------------------------- properties --
    def compile_properties(self, decls: tuple[ast.PropertyDecl, ...]) -> None:
        if decls:
            self.use(":semantics", decls[0].span)
        by_key: dict[str, ast.PropertyDecl] = {}
        for decl in decls:
            key = decl.name.key
            if key in by_key:
                first = by_key[key].name.span
                self.d.error(decl.name.span, f"property '{decl.name.text}' is declared twice (first at {first.line}:{first.column})")
                continue
            by_key[key] = decl
        for key, decl in by_key.items():
            if decl.parent is not None and decl.parent.key not in by_key:
                hint = did_you_mean(decl.parent.text, (d.name.text for d in by_key.values()))
                self.d.error(decl.parent.span, f"undeclared property '{decl.parent.text}'{hint}")
        in_cycle: set[str] = set()
        for key, decl in by_key.items():
            cycle = _find_cycle(key, lambda k: [by_key[k].parent.key] if by_key[k].parent and by_key[k].parent.key in by_key else [])
            if cycle and cycle[0] == key and key not in in_cycle:
                in_cycle.update(cycle)
                names = " -> ".join(by_key[c].name.text for c in cycle + [key])
                self.d.error(decl.name.span, f"property '{decl.name.text}' is its own subtype ({names})")
        for key, decl in by_key.items():
            kinds = {k.key for k in decl.kinds}
            if len(kinds) > 1:
                self.d.error(decl.kinds[1].span, f"property '{decl.name.text}' cannot be both :static and :dynamic")
            dynamic = self._dynamic(key, by_key, set())
            if dynamic is None:
                self.d.error(decl.name.span, f"property '{decl.name.text}' needs :static or :dynamic (or a :subtype-of one that has it)")
                dynamic = False
            parent = by_key[decl.parent.key].name.text if decl.parent and decl.parent.key in by_key else None
            if decl.kinds and parent is not None and key not in in_cycle:
                parent_dynamic = self._dynamic(decl.parent.key, by_key, {key})
                if parent_dynamic is not None and parent_dynamic != dynamic:
                    # A change of the subtype is a change of the supertype, and the other way round.
                    self.d.error(
                        decl.kinds[0].span,
                        f"property '{decl.name.text}' is {decl.kinds[0].text}, but its supertype '{parent}' is "
                        f"{':dynamic' if parent_dynamic else ':static'}; a subtype has the kind of its supertype",
                    )
            self.properties[key] = m.Property(decl.name.text, dynamic, parent, decl.span)

    def _dynamic(self, key: str, by_key: dict[str, ast.PropertyDecl], seen: set[str]) -> bool | None:
        decl = by_key[key]
        if decl.kinds:
            return decl.kinds[0].key == ":dynamic"
        if decl.parent is None or decl.parent.key not in by_key or key in seen:
            return None
        return self._dynamic(decl.parent.key, by_key, seen | {key})

    def compile_relations(self, idents: tuple[ast.Ident, ...]) -> None:
        for ident in idents:
            self.use(":semantics", ident.span)
            if builtin_relation(ident.text):
                self.d.error(ident.span, f"'{ident.text}' is a built-in relation and needs no declaration")
            elif ident.key in self.relations:
                self.d.warning(ident.span, f"relation '{ident.text}' is declared twice")
            else:
                self.relations[ident.key] = ident.text

    # --------------------------------------------------------- predicates --
    def declare_predicate(self, decl: ast.PredicateDecl) -> None:
        key = decl.name.key
        if key in self.predicates:
            first = self.predicates[key].span
            self.d.error(decl.name.span, f"predicate '{decl.name.text}' is declared twice (first at {first.line}:{first.column})")
            return
        # Repeated variables are tolerated in declarations (logistics writes (in ?obj ?obj)).
        params = self.parameters(decl.params, f"predicate '{decl.name.text}'", unique=False)
        self.predicates[key] = m.Predicate(decl.name.text, params, (), decl.span)

    def predicate_semantics(self, decl: ast.PredicateDecl) -> None:
        pred = self.predicates.get(decl.name.key)
        if decl.semantics is None or pred is None or pred.span is not decl.span:
            return
        scope = _Scope(pred.params)
        tuples = self.relation_tuples(decl.semantics, scope, f"the :semantics of predicate '{pred.name}'", action=None)
        self.predicates[decl.name.key] = m.Predicate(pred.name, pred.params, tuples, pred.span)

    def declare_function(self, decl: ast.FunctionDecl) -> None:
        key = decl.name.key
        self.use(":action-costs", decl.span)
        if key in self.functions:
            self.d.error(decl.name.span, f"function '{decl.name.text}' is declared twice")
            return
        if decl.type is not None and decl.type.key != "number":
            self.d.error(decl.type.span, f"function '{decl.name.text}' has type '{decl.type.text}': only numeric functions (action costs) are supported")
        params = self.parameters(decl.params, f"function '{decl.name.text}'", unique=False)
        self.functions[key] = m.Function(decl.name.text, params, "number", decl.span)

    # ---------------------------------------------------------- semantics --
    def relation_tuples(
        self, nodes: tuple[ast.RelationTuple, ...], scope: _Scope, where: str, action: str | None
    ) -> tuple[m.RelationTuple, ...]:
        out = []
        for node in nodes:
            self.use(":semantics", node.span)
            if not node.entity.is_variable and node.entity.key in (m.TRUE, m.FALSE) and node.entity.key not in self.objects:
                self.d.error(node.entity.span, f"the entity of a RelationTuple is a variable or a constant, not '{node.entity.text}'")
            entity = self.tuple_term(node.entity, scope, where)
            prop = self.properties.get(node.disposition.key)
            if prop is None:
                hint = did_you_mean(node.disposition.text, (p.name for p in self.properties.values()))
                self.d.error(
                    node.disposition.span,
                    f"undeclared property '{node.disposition.text}'{hint or '; declare it in (:properties ...)'}",
                )
                disposition = node.disposition.text
            else:
                disposition = prop.name
                if action is not None and not prop.dynamic:
                    self.d.error(
                        node.disposition.span,
                        f"action '{action}' changes the static property '{prop.name}' of {entity}; "
                        f"only :dynamic properties can be changed",
                    )
            relation = self.relation_name(node.relation, len(node.params), node.span)
            params = tuple(
                p.value if isinstance(p, ast.Number) else self.tuple_term(p, scope, where) for p in node.params
            )
            out.append(m.RelationTuple(entity, disposition, relation, params, node.span))
        return tuple(out)

    def tuple_term(self, ident: ast.Ident, scope: _Scope, where: str) -> str:
        if not ident.is_variable and ident.key in (m.TRUE, m.FALSE) and ident.key not in self.objects:
            return ident.key
        name, _ = self.term(ident, scope, where)
        return name

    def relation_name(self, ident: ast.Ident, n_params: int, span: Span) -> str:
        builtin = builtin_relation(ident.text)
        if builtin is not None:
            if builtin.params is not None and n_params != builtin.params:
                self.d.error(span, f"relation '{builtin.name}' takes {_count(builtin.params, 'parameter')}, but {n_params} given")
            return builtin.name
        if ident.key in self.relations:
            return self.relations[ident.key]
        pool = list(self.relations.values()) + list(BUILTIN_RELATIONS)
        hint = did_you_mean(ident.text, pool)
        self.d.error(ident.span, f"undeclared relation '{ident.text}'{hint or '; declare it in (:relations ...)'}")
        return ident.text

    def compile_attachments(self, decls: tuple[ast.AttachmentDecl, ...]) -> dict[str, m.Attachment]:
        out: dict[str, m.Attachment] = {}
        for decl in decls:
            self.use(":semantics", decl.span)
            key = decl.name.key
            pred = self.predicates.get(key)
            relation = self.relations.get(key)
            if pred is None and relation is None:
                if builtin_relation(decl.name.text):
                    self.d.error(decl.name.span, f"'{decl.name.text}' is a built-in relation and cannot be bound to an evaluator")
                else:
                    pool = [p.name for p in self.predicates.values()] + list(self.relations.values())
                    self.d.error(decl.name.span, f"'{decl.name.text}' is neither a predicate nor a declared relation{did_you_mean(decl.name.text, pool)}")
                continue
            name = pred.name if pred is not None else relation
            if key in out:
                self.d.error(decl.name.span, f"'{name}' is bound to an evaluator twice")
                continue
            if isinstance(decl.evaluator, ast.String):
                evaluator = decl.evaluator.value
                if not evaluator.startswith("python:"):
                    self.d.error(decl.evaluator.span, f"a quoted evaluator must be 'python:module:function', not '{evaluator}'")
                    continue
                problem = python_reference_error(evaluator)
                if problem:
                    self.d.error(decl.evaluator.span, problem)
                    continue
            else:
                evaluator = decl.evaluator.text.lower()
                spec = EVALUATORS.get(evaluator)
                if spec is None:
                    hint = did_you_mean(evaluator, EVALUATORS)
                    self.d.error(decl.evaluator.span, f"unknown evaluator '{decl.evaluator.text}'{hint or '; see affpddl evaluators'}")
                    continue
                wanted = PREDICATE if pred is not None else RELATION
                if spec.kind != wanted:
                    self.d.error(decl.evaluator.span, f"'{spec.name}' evaluates a {spec.kind}, but '{name}' is a {wanted}")
                    continue
                if pred is not None and len(spec.slots) != len(pred.params):
                    self.d.error(
                        decl.evaluator.span,
                        f"'{spec.name}' takes {_count(len(spec.slots), 'argument')} ({', '.join(spec.slots)}), "
                        f"but predicate '{pred.name}' has {len(pred.params)}",
                    )
                    continue
            out[key] = m.Attachment(name, evaluator, decl.span)
        return out

    def check_relation_arities(self, attachments: dict[str, m.Attachment], actions: tuple[m.Action, ...]) -> None:
        """A tuple whose relation is bound to a built-in evaluator gives it its parameters."""
        bound = {}
        for att in attachments.values():
            spec = EVALUATORS.get(att.evaluator)
            if spec is not None and spec.kind == RELATION:
                bound[att.name.lower()] = spec
        if not bound:
            return
        tuples = [t for p in self.predicates.values() for t in p.semantics]
        tuples += [t for action in actions for t in action.semantics]
        for t in tuples:
            spec = bound.get(t.relation.lower())
            if spec is not None and len(t.params) != len(spec.slots) - 1:
                self.d.error(
                    t.span,
                    f"relation '{t.relation}' is evaluated by '{spec.name}', which takes "
                    f"{_count(len(spec.slots) - 1, 'parameter')} ({', '.join(spec.slots[1:])}), but {len(t.params)} "
                    f"{'is' if len(t.params) == 1 else 'are'} given",
                )

    # ------------------------------------------------------------ actions --
    def compile_actions(self, decls: tuple[ast.ActionDecl, ...]) -> tuple[m.Action, ...]:
        seen: dict[str, ast.ActionDecl] = {}
        out = []
        for decl in decls:
            key = decl.name.key
            if key in seen:
                first = seen[key].name.span
                self.d.error(decl.name.span, f"action '{decl.name.text}' is declared twice (first at {first.line}:{first.column})")
                continue
            seen[key] = decl
            out.append(self.action(decl))
        return tuple(out)

    def action(self, decl: ast.ActionDecl) -> m.Action:
        name = decl.name.text
        where = f"action '{name}'"
        params = self.parameters(decl.params, where)
        scope = _Scope(params)
        pre = self.condition(decl.precondition, scope, where) if decl.precondition is not None else m.TRUTH
        effects: list[m.Effect] = []
        costs: list[m.CostEffect] = []
        if decl.effect is not None:
            self.effect(decl.effect, scope, where, (), m.TRUTH, effects, costs)
        semantics = self.relation_tuples(decl.semantics or (), scope, f"the :semantics of {where}", action=name)
        if decl.effect is None and decl.semantics is None:
            self.d.warning(decl.name.span, f"action '{name}' has neither :effect nor :semantics: it changes nothing")
        return m.Action(name, params, pre, tuple(effects), tuple(costs), semantics, decl.span)

    def effect(self, node: ast.Effect, scope: _Scope, where: str, variables, condition, effects, costs) -> None:
        if isinstance(node, ast.AndEffect):
            for part in node.parts:
                self.effect(part, scope, where, variables, condition, effects, costs)
        elif isinstance(node, (ast.AddEffect, ast.DeleteEffect)):
            atom = self.atom(node.atom, scope, where)
            effects.append(m.Effect(atom, isinstance(node, ast.DeleteEffect), variables, condition, node.span))
        elif isinstance(node, ast.ForallEffect):
            self.use(":conditional-effects", node.span)
            params = self.parameters(node.variables, "'forall'")
            self.effect(node.body, scope.push(params), where, variables + params, condition, effects, costs)
        elif isinstance(node, ast.WhenEffect):
            self.use(":conditional-effects", node.span)
            cond = self.condition(node.condition, scope, where)
            both = cond if condition == m.TRUTH else m.And((condition, cond), node.span)
            self.effect(node.body, scope, where, variables, both, effects, costs)
        elif isinstance(node, ast.IncreaseEffect):
            self.use(":action-costs", node.span)
            target = self.function_term(node.target, scope, where)
            if isinstance(node.amount, ast.Number):
                amount = node.amount.value
                if amount < 0:
                    self.d.error(node.amount.span, "an action cost must not be negative")
            else:
                amount = self.function_term(node.amount, scope, where)
            costs.append(m.CostEffect(target, amount, variables, condition, node.span))
        else:  # pragma: no cover - the grammar builds no other effect
            raise TypeError(f"unknown effect node {node!r}")


class ProblemCompiler(_Compiler):
    def __init__(self, problem: ast.Problem, domain: m.Domain, diagnostics: Diagnostics) -> None:
        super().__init__(diagnostics)
        self.ast = problem
        self.domain = domain
        self.types = domain.types
        self.predicates = domain.predicates
        self.functions = domain.functions
        self.object_word = "object"
        for name, types in domain.constants.items():
            self.objects[name.lower()] = types
            self.object_names[name.lower()] = name

    def run(self) -> m.Problem:
        a = self.ast
        dom = self.domain
        if a.domain_name is None:
            self.d.warning(a.name.span, "the problem does not name its domain (:domain NAME)")
        elif a.domain_name.key != dom.name.lower():
            self.d.warning(a.domain_name.span, f"the problem is for domain '{a.domain_name.text}', but the domain is '{dom.name}'")
        requirements = self.compile_requirements(a.requirements)
        objects = self.declare_objects(a.objects, "object")
        init, numeric = self.compile_init(a.init)
        if a.goal is None:
            self.d.error(a.name.span, f"problem '{a.name.text}' has no :goal")
            goal = m.TRUTH
        else:
            goal = self.condition(a.goal, _Scope(), "the goal")
        metric = self.compile_metric(a.metric) if a.metric is not None else None
        all_objects = {self.object_names[k]: t for k, t in self.objects.items()}
        scene = None
        named: set[str] = set()
        if a.scene is not None:
            self.use(":semantics", a.span)
            scene, named = compile_scene(a, self.domain, all_objects, self.d)
        self.check_geometry(scene, all_objects, named)
        declared = req.closure(dom.requirements + requirements) | {":strips"}
        self.warn_undeclared(declared)
        return m.Problem(
            name=a.name.text,
            domain_name=a.domain_name.text if a.domain_name else dom.name,
            requirements=requirements,
            objects=objects,
            init=tuple(dict.fromkeys(init)),
            numeric_init=tuple(numeric),
            goal=goal,
            metric=metric,
            scene=scene,
            span=a.span,
        )

    def compile_init(self, elements) -> tuple[list[m.Atom], list[m.NumericFact]]:
        atoms: list[m.Atom] = []
        numeric: dict[tuple, m.NumericFact] = {}
        scope = _Scope()
        for el in elements:
            if isinstance(el, ast.Atom):
                if self._ground(el.args):
                    atoms.append(self.atom(el, scope, "the initial state"))
            elif isinstance(el, ast.Not):
                self.d.warning(el.span, "a negative literal in :init says nothing: the initial state is closed-world")
            else:
                self.use(":action-costs", el.span)
                if self._ground(el.target.args):
                    target = self.function_term(el.target, scope, "the initial state")
                    key = (target.name.lower(), target.args)
                    if key in numeric:
                        self.d.error(el.span, f"({target.name}{''.join(' ' + a for a in target.args)}) is given a value twice")
                    numeric[key] = m.NumericFact(target, el.value.value, el.span)
        return atoms, list(numeric.values())

    def _ground(self, args: tuple[ast.Ident, ...]) -> bool:
        for arg in args:
            if arg.is_variable:
                self.d.error(arg.span, f"the initial state must be ground, but {arg.text} is a variable")
                return False
        return True

    def compile_metric(self, node: ast.Metric) -> m.Metric:
        direction = node.direction.key
        if direction not in ("minimize", "maximize"):
            self.d.error(node.direction.span, f"expected 'minimize' or 'maximize', found '{node.direction.text}'")
        return m.Metric(direction != "maximize", self._metric_expr(node.expression))

    def _metric_expr(self, node):
        if isinstance(node, ast.Number):
            return node.value
        if isinstance(node, ast.FunctionTerm):
            if node.name.key == "total-time" and node.name.key not in self.functions:
                return m.FunctionTerm("total-time", (), node.span)
            return self.function_term(node, _Scope(), "the metric")
        return m.MetricOp(node.op, tuple(self._metric_expr(a) for a in node.args))

    def check_geometry(self, scene, all_objects: dict[str, tuple[str, ...]], named: set[str]) -> None:
        """Objects that can be an argument of a geometric attachment need geometry in :scene.

        An object that can fill slots of several kinds (an untyped parameter can
        take any object) needs one scene entry of one of those kinds."""
        needs: dict[str, dict[str, tuple[str, str]]] = {}  # object -> slot kind -> (predicate, evaluator)
        for attachment in self.domain.attachments.values():
            spec = EVALUATORS.get(attachment.evaluator)
            pred = self.domain.predicates.get(attachment.name.lower())
            if spec is None or pred is None:
                continue
            for slot, param in zip(spec.slots, pred.params):
                for obj in self.types.objects_of(param.types, all_objects):
                    needs.setdefault(obj, {}).setdefault(slot, (pred.name, spec.name))
        if not needs:
            return
        if scene is None:
            names = ", ".join(sorted(needs))
            self.d.error(self.ast.name.span, f"problem '{self.ast.name.text}' has no :scene, but the domain's attachments need geometry for {names}")
            return
        have: dict[str, str] = {name: "body" for name in scene.bodies}
        have.update((name, "region") for name in scene.regions)
        if scene.robot is not None:
            have[scene.robot.name] = "robot"
        for obj, slots in needs.items():
            if obj in named and obj not in have:
                continue  # its scene entry has an error of its own
            kind = have.get(obj)
            if kind in slots:
                continue
            pred, evaluator = next(iter(slots.values()))
            wanted = " or ".join(f"a {k}" for k in slots)
            if kind is None:
                add = " or ".join(f"({k} {obj} ...)" for k in slots)
                self.d.error(
                    self._object_span(obj),
                    f"object '{obj}' needs {wanted} in :scene: it can be an argument of '{pred}', "
                    f"which is evaluated by '{evaluator}'; add {add}",
                )
            else:
                self.d.error(
                    self._object_span(obj),
                    f"object '{obj}' is a {kind} in :scene, but it can be an argument of '{pred}' "
                    f"({evaluator}) only as {wanted}",
                )

    def _object_span(self, name: str) -> Span:
        for entry in self.ast.objects:
            if entry.name.text == name:
                return entry.name.span
        return self.ast.name.span


def _find_cycle(start: str, successors) -> list[str] | None:
    """A path start -> ... that returns to start, if any (depth-first)."""
    path: list[str] = []
    on_path: set[str] = set()
    done: set[str] = set()

    def visit(node: str) -> list[str] | None:
        if node in on_path:
            return path[path.index(node):]
        if node in done:
            return None
        path.append(node)
        on_path.add(node)
        for nxt in successors(node):
            found = visit(nxt)
            if found:
                return found
        path.pop()
        on_path.discard(node)
        done.add(node)
        return None

    return visit(start)


def _count(n: int, word: str) -> str:
    return f"{n} {word}{'' if n == 1 else 's'}"


def compile_domain(domain: ast.Domain, diagnostics: Diagnostics) -> m.Domain:
    return DomainCompiler(domain, diagnostics).run()


def compile_problem(problem: ast.Problem, domain: m.Domain, diagnostics: Diagnostics) -> m.Problem:
    return ProblemCompiler(problem, domain, diagnostics).run()
