"""Builds the AST (affpddl.grammar.ast) while lark's LALR parser runs.

Each method is named after the grammar rule (or alias) it builds, as in the
`pddl` package.  Because the parentheses are named terminals, every method sees
the opening and closing token and gives its node the exact span.  The few
faults that the grammar cannot express (a typed list that starts with "- t",
an action part given twice) are reported here, with positions.
"""

from __future__ import annotations

from lark import Token, Transformer

from affpddl.diagnostics import Diagnostics, Source, Span
from affpddl.grammar import ast

class _TypeMarker:
    """`- t` or `- (either a b)` inside a typed list (internal to this module)."""

    __slots__ = ("types", "span")

    def __init__(self, types: tuple[ast.Ident, ...], span: Span) -> None:
        self.types = types
        self.span = span


class Header:
    """`(domain NAME)` or `(problem NAME)` after `define`; the parser's error
    messages read it off the stack to name the open form."""

    __slots__ = ("kind", "name")

    def __init__(self, kind: str, name: ast.Ident) -> None:
        self.kind = kind
        self.name = name


class _Part:
    """A keyword-introduced piece of a larger form: `:precondition gd`, `:semantics (...)`."""

    __slots__ = ("kind", "keyword", "value")

    def __init__(self, kind: str, keyword: ast.Ident, value) -> None:
        self.kind = kind
        self.keyword = keyword
        self.value = value


class AstBuilder(Transformer):
    """The inline transformer; `reset` points it at the next file before a parse."""

    def __init__(self) -> None:
        super().__init__(visit_tokens=False)
        self.source = Source("<none>", "")
        self.diagnostics = Diagnostics()

    def reset(self, source: Source, diagnostics: Diagnostics) -> None:
        self.source = source
        self.diagnostics = diagnostics

    # ------------------------------------------------------------ helpers --
    def _tspan(self, tok: Token) -> Span:
        return Span(self.source, tok.line, tok.column, tok.end_line, tok.end_column)

    def _between(self, first: Token, last: Token) -> Span:
        return Span(self.source, first.line, first.column, last.end_line, last.end_column)

    def _ident(self, tok: Token) -> ast.Ident:
        return ast.Ident(str(tok), Span(self.source, tok.line, tok.column, tok.end_line, tok.end_column))

    def _value(self, tok):
        """A token in a value position (term, tuple parameter, scene datum) as an AST node."""
        if not isinstance(tok, Token):
            return tok
        kind = tok.type
        if kind == "NUMBER":
            return ast.Number(float(tok), str(tok), self._tspan(tok))
        if kind == "STRING":
            return ast.String(str(tok)[1:-1], self._tspan(tok))
        return self._ident(tok)

    def _group(self, items: list, what: str) -> tuple[ast.TypedName, ...]:
        """Group a flat typed list `a b - t c` into typed names."""
        out: list[ast.TypedName] = []
        pending: list[ast.Ident] = []
        for item in items:
            if isinstance(item, _TypeMarker):
                if not pending:
                    self.diagnostics.error(item.span, f"expected {what} before '- type'")
                    continue
                for name in pending:
                    out.append(ast.TypedName(name, item.types, name.span.to(item.span)))
                pending.clear()
            else:
                pending.append(self._ident(item))
        out.extend(ast.TypedName(name, (), name.span) for name in pending)
        return tuple(out)

    # --------------------------------------------------------------- start --
    def start(self, children):
        return children[0]

    # -------------------------------------------------------------- domain --
    def domain_name(self, c):
        return Header("domain", self._ident(c[2]))

    def problem_name(self, c):
        return Header("problem", self._ident(c[2]))

    def _sectioned(self, c, header: str):
        """Sort the top-level parts of a domain or problem: list-valued sections
        (merged, with a warning, when repeated), single parts and actions."""
        lists: dict[str, list] = {}
        singles: dict[str, object] = {}
        sections: list[ast.Section] = []
        for part in c[3:-1]:
            keyword = part.keyword
            sections.append(ast.Section(keyword, keyword.span))
            key = keyword.key
            if part.kind == "section":
                if key in lists:
                    self.diagnostics.warning(
                        keyword.span, f"second {keyword.text} section in this {header}; its entries are merged"
                    )
                lists.setdefault(key, []).extend(part.value)
            elif part.kind == "action":
                lists.setdefault(key, []).append(part.value)
            elif key in singles:
                self.diagnostics.error(keyword.span, f"{keyword.text} given twice in this {header}")
            else:
                singles[key] = part.value
        return lists, singles, tuple(sections)

    def domain(self, c):
        lists, _, sections = self._sectioned(c, "domain")
        return ast.Domain(
            name=c[2].name,
            requirements=tuple(lists.get(":requirements", ())),
            types=tuple(lists.get(":types", ())),
            constants=tuple(lists.get(":constants", ())),
            predicates=tuple(lists.get(":predicates", ())),
            functions=tuple(lists.get(":functions", ())),
            properties=tuple(lists.get(":properties", ())),
            relations=tuple(lists.get(":relations", ())),
            attachments=tuple(lists.get(":attachments", ())),
            actions=tuple(lists.get(":action", ())),
            sections=sections,
            source=self.source,
            span=self._between(c[0], c[-1]),
        )

    def _section(self, c, value) -> _Part:
        return _Part("section", self._ident(c[1]), value)

    def requirements(self, c):
        return self._section(c, [self._ident(t) for t in c[2:-1]])

    def types_def(self, c):
        return self._section(c, c[2])

    def constants_def(self, c):
        return self._section(c, c[2])

    def objects_def(self, c):
        return self._section(c, c[2])

    def typed_names(self, c):
        return self._group(c, "a name")

    def typed_variables(self, c):
        return self._group(c, "a ?variable")

    def type_marker(self, c):
        ref = c[1]
        if isinstance(ref, Token):
            types = (self._ident(ref),)
            return _TypeMarker(types, self._between(c[0], ref))
        types, span = ref
        return _TypeMarker(types, self._tspan(c[0]).to(span))

    def either(self, c):
        return tuple(self._ident(t) for t in c[2:-1]), self._between(c[0], c[-1])

    def predicates_def(self, c):
        return self._section(c, c[2:-1])

    def predicate_decl(self, c):
        semantics = c[4].value if len(c) > 4 else None
        return ast.PredicateDecl(self._ident(c[1]), c[2], semantics, self._between(c[0], c[3]))

    def functions_def(self, c):
        out: list[ast.FunctionDecl] = []
        pending: list[ast.FunctionDecl] = []
        for item in c[2:-1]:
            if isinstance(item, _TypeMarker):
                if not pending:
                    self.diagnostics.error(item.span, "expected a function declaration before '- type'")
                    continue
                for decl in pending:
                    out.append(ast.FunctionDecl(decl.name, decl.params, item.types[0], decl.span))
                pending.clear()
            else:
                pending.append(item)
        out.extend(pending)
        return self._section(c, out)

    def function_decl(self, c):
        return ast.FunctionDecl(self._ident(c[1]), c[2], None, self._between(c[0], c[-1]))

    # -------------------------------------------------- semantics extension --
    def properties_def(self, c):
        return self._section(c, c[2:-1])

    def property_decl(self, c):
        kinds: list[ast.Ident] = []
        parent = None
        for opt in c[2:-1]:
            if isinstance(opt, Token):
                kinds.append(self._ident(opt))
            elif parent is not None:
                self.diagnostics.error(opt.keyword.span, "a property has at most one :subtype-of")
            else:
                parent = opt.value
        return ast.PropertyDecl(self._ident(c[1]), tuple(kinds), parent, self._between(c[0], c[-1]))

    def subtype_of(self, c):
        return _Part("subtype-of", self._ident(c[0]), self._ident(c[1]))

    def relations_def(self, c):
        return self._section(c, [self._ident(t) for t in c[2:-1]])

    def attachments_def(self, c):
        return self._section(c, c[2:-1])

    def attachment(self, c):
        return ast.AttachmentDecl(self._ident(c[1]), self._value(c[2]), self._between(c[0], c[-1]))

    def semantics(self, c):
        return _Part("semantics", self._ident(c[0]), tuple(c[2:-1]))

    def relation_tuple(self, c):
        return ast.RelationTuple(
            self._ident(c[1]),
            self._ident(c[2]),
            self._ident(c[3]),
            tuple(self._value(v) for v in c[4:-1]),
            self._between(c[0], c[-1]),
        )

    # ------------------------------------------------------------- actions --
    def action_def(self, c):
        name = self._ident(c[2])
        parts: dict[str, object] = {}
        for part in c[3:-1]:
            if part.kind in parts:
                self.diagnostics.error(part.keyword.span, f"{part.keyword.text} given twice in action '{name.text}'")
                continue
            parts[part.kind] = part.value
        decl = ast.ActionDecl(
            name,
            parts.get("parameters", ()),
            parts.get("precondition"),
            parts.get("effect"),
            parts.get("semantics"),
            self._between(c[0], c[-1]),
        )
        return _Part("action", self._ident(c[1]), decl)

    def parameters(self, c):
        return _Part("parameters", self._ident(c[0]), c[2])

    def precondition(self, c):
        return _Part("precondition", self._ident(c[0]), c[1])

    def effect_part(self, c):
        return _Part("effect", self._ident(c[0]), c[1])

    # ----------------------------------------------------------- formulas --
    def atomic_formula(self, c):
        return ast.Atom(self._ident(c[1]), tuple(self._ident(t) for t in c[2:-1]), self._between(c[0], c[-1]))

    def gd_empty(self, c):
        return ast.And((), self._between(c[0], c[-1]))

    def gd_and(self, c):
        return ast.And(tuple(c[2:-1]), self._between(c[0], c[-1]))

    def gd_or(self, c):
        return ast.Or(tuple(c[2:-1]), self._between(c[0], c[-1]))

    def gd_not(self, c):
        return ast.Not(c[2], self._between(c[0], c[-1]))

    def gd_imply(self, c):
        return ast.Imply(c[2], c[3], self._between(c[0], c[-1]))

    def gd_exists(self, c):
        return ast.Exists(c[3], c[5], self._between(c[0], c[-1]))

    def gd_forall(self, c):
        return ast.Forall(c[3], c[5], self._between(c[0], c[-1]))

    def gd_equal(self, c):
        return ast.Equal(self._ident(c[2]), self._ident(c[3]), self._between(c[0], c[-1]))

    # ------------------------------------------------------------ effects --
    def eff_add(self, c):
        atom = c[0]
        return ast.AddEffect(atom, atom.span)

    def eff_empty(self, c):
        return ast.AndEffect((), self._between(c[0], c[-1]))

    def eff_and(self, c):
        return ast.AndEffect(tuple(c[2:-1]), self._between(c[0], c[-1]))

    def eff_del(self, c):
        return ast.DeleteEffect(c[2], self._between(c[0], c[-1]))

    def eff_forall(self, c):
        return ast.ForallEffect(c[3], c[5], self._between(c[0], c[-1]))

    def eff_when(self, c):
        return ast.WhenEffect(c[2], c[3], self._between(c[0], c[-1]))

    def eff_increase(self, c):
        return ast.IncreaseEffect(c[2], self._value(c[3]), self._between(c[0], c[-1]))

    def f_head(self, c):
        if len(c) == 1:
            name = self._ident(c[0])
            return ast.FunctionTerm(name, (), name.span)
        return ast.FunctionTerm(self._ident(c[1]), tuple(self._ident(t) for t in c[2:-1]), self._between(c[0], c[-1]))

    # ------------------------------------------------------------- problem --
    def problem(self, c):
        lists, singles, sections = self._sectioned(c, "problem")
        return ast.Problem(
            name=c[2].name,
            domain_name=singles.get(":domain"),
            requirements=tuple(lists.get(":requirements", ())),
            objects=tuple(lists.get(":objects", ())),
            init=tuple(lists.get(":init", ())),
            goal=singles.get(":goal"),
            metric=singles.get(":metric"),
            scene=singles.get(":scene"),
            sections=sections,
            source=self.source,
            span=self._between(c[0], c[-1]),
        )

    def problem_domain(self, c):
        return _Part("single", self._ident(c[1]), self._ident(c[2]))

    def init_def(self, c):
        return self._section(c, c[2:-1])

    def init_not(self, c):
        return ast.Not(c[2], self._between(c[0], c[-1]))

    def init_numeric(self, c):
        return ast.NumericInit(c[2], self._value(c[3]), self._between(c[0], c[-1]))

    def goal_def(self, c):
        return _Part("single", self._ident(c[1]), c[2])

    def metric_def(self, c):
        metric = ast.Metric(self._ident(c[2]), self._value(c[3]), self._between(c[0], c[-1]))
        return _Part("single", self._ident(c[1]), metric)

    def metric_op(self, c):
        return ast.MetricOp(str(c[1]), tuple(self._value(v) for v in c[2:-1]), self._between(c[0], c[-1]))

    def scene_def(self, c):
        return _Part("single", self._ident(c[1]), tuple(self._value(d) for d in c[2:-1]))

    def datum_list(self, c):
        return ast.DatumList(tuple(self._value(d) for d in c[1:-1]), self._between(c[0], c[-1]))
