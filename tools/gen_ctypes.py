#!/usr/bin/env python3
"""Generate the ctypes mirror of a C header (include/morphwatt.h) and a C probe of it.

    python3 tools/gen_ctypes.py               write plugins/freecad/_morphwatt_abi.py
    python3 tools/gen_ctypes.py --check       fail (status 1) when that file is not what
                                              the header gives (the drift test)
    python3 tools/gen_ctypes.py --probe P.c   write a C/C++ probe of the header to P.c

The mirror is plain ctypes (FreeCAD's Python has only the standard library): one
class per struct with its ``_fields_``, one incomplete class per opaque handle,
the ``#define`` constants, each enum's members and its C type, and
``PROTOTYPES``: restype, argtypes and parameter names of every function.

The probe includes the header and prints what the C compiler makes of it:
``sizeof``/alignment of every struct and enum, ``offsetof``/``sizeof`` of every
field, the value of every constant and enum member and, compiled as C++, each
function's signature reduced to sizes and kinds (see ``signature_code``).
plugins/freecad/tests/test_abi.py compares that output with the mirror.

The parser reads the subset of C that cbindgen writes (and a little more),
after evaluating the header's preprocessor conditionals for a C11 compiler that
is neither C++ nor GNU: object-like ``#define``s, structs, opaque struct
typedefs, enums (C enums and cbindgen's ``enum X`` + ``typedef uint32_t X``),
plain typedefs and function declarations; types built from the C scalar types,
``<stdint.h>``/``<stddef.h>``/``<stdbool.h>`` names, ``struct``/``enum`` tags,
pointers, ``const`` and fixed-size arrays. Anything else (unions, bit-fields,
function pointers, variadic functions, function-like macros named MW_...) is
an error naming the line, never skipped.
"""

import argparse
import ast
import os
import re
import sys
import textwrap

ROOT = os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
HEADER = os.path.join(ROOT, "include", "morphwatt.h")
MODULE = os.path.join(ROOT, "plugins", "freecad", "_morphwatt_abi.py")


class HeaderError(Exception):
    """The header holds something the generator does not understand."""


# ---------------------------------------------------------------------------
# C types.

#: C scalar and standard typedef names -> their ctypes type.
SCALARS = {
    "bool": "ctypes.c_bool", "_Bool": "ctypes.c_bool", "char": "ctypes.c_char",
    "signed char": "ctypes.c_byte", "unsigned char": "ctypes.c_ubyte",
    "short": "ctypes.c_short", "unsigned short": "ctypes.c_ushort",
    "int": "ctypes.c_int", "unsigned int": "ctypes.c_uint",
    "long": "ctypes.c_long", "unsigned long": "ctypes.c_ulong",
    "long long": "ctypes.c_longlong", "unsigned long long": "ctypes.c_ulonglong",
    "float": "ctypes.c_float", "double": "ctypes.c_double", "long double": "ctypes.c_longdouble",
    "int8_t": "ctypes.c_int8", "uint8_t": "ctypes.c_uint8",
    "int16_t": "ctypes.c_int16", "uint16_t": "ctypes.c_uint16",
    "int32_t": "ctypes.c_int32", "uint32_t": "ctypes.c_uint32",
    "int64_t": "ctypes.c_int64", "uint64_t": "ctypes.c_uint64",
    "size_t": "ctypes.c_size_t", "ptrdiff_t": "ctypes.c_ssize_t",
    "intptr_t": "ctypes.c_ssize_t", "uintptr_t": "ctypes.c_size_t",
}

#: Words that may combine into one scalar type name ("unsigned long long int").
_TYPE_WORDS = {"void", "bool", "_Bool", "char", "short", "int", "long", "float", "double",
               "signed", "unsigned"}


def _scalar_name(words, line):
    """The canonical name of a multi-word builtin type ("unsigned long int" ->
    "unsigned long")."""
    w = list(words)
    if w == ["void"]:
        return "void"
    signed = "signed" in w
    unsigned = "unsigned" in w
    rest = [x for x in w if x not in ("signed", "unsigned")]
    if signed and unsigned:
        raise HeaderError("line %d: both signed and unsigned" % line)
    if rest.count("long") == 2:
        base = "long long"
    elif "long" in rest and "double" in rest:
        base = "long double"
    elif "long" in rest:
        base = "long"
    elif "short" in rest:
        base = "short"
    elif "char" in rest:
        base = "char"
    elif rest in ([], ["int"]):
        base = "int"
    elif len(rest) == 1:
        base = rest[0]
    else:
        raise HeaderError("line %d: unknown type %r" % (line, " ".join(w)))
    if base == "char":
        return "unsigned char" if unsigned else ("signed char" if signed else "char")
    if unsigned:
        return "unsigned " + base
    return base


class CType:
    """A C type: ``base`` (a scalar name, "void", or a struct/enum/typedef name),
    whether the base is const, one const flag per pointer level (outermost last)
    and array dimensions (ints or constant names)."""

    def __init__(self, base, const=False, pointers=(), dims=(), tag=""):
        self.base, self.const, self.tag = base, const, tag
        self.pointers, self.dims = list(pointers), list(dims)

    def c(self, name=""):
        """C spelling, e.g. ``const struct MwMesh *mesh`` or ``double m[3]``."""
        text = ("const " if self.const else "") + (self.tag + " " if self.tag else "") + self.base
        for const in self.pointers:
            text += " *" + (" const" if const else "")
        text = text.replace("* *", "**")
        if name:
            text += ("" if text.endswith("*") else " ") + name
        return text + "".join("[%s]" % d for d in self.dims)


# ---------------------------------------------------------------------------
# Preprocessor: conditionals evaluated, object-like macros collected.

_DIRECTIVE = re.compile(r"^\s*#\s*(\w+)\s*(.*?)\s*$")
_INT = re.compile(r"^(0[xX][0-9a-fA-F]+|0[0-7]*|[1-9][0-9]*)([uUlL]*)$")
_FLOAT = re.compile(r"^((?:\d+\.\d*|\.\d+)(?:[eE][-+]?\d+)?|\d+[eE][-+]?\d+)[fFlL]?$")

#: The compiler the mirror is for: C11, not C++, not GNU (so GNU-only
#: attribute macros expand to nothing).
PREDEFINED = {"__STDC__": "1", "__STDC_VERSION__": "201112L"}


def _strip_block_comments(text):
    """``/* ... */`` replaced by as many newlines (line numbers stay right)."""
    return re.sub(r"/\*.*?\*/", lambda m: "\n" * m.group(0).count("\n"), text, flags=re.S)


def _eval_number(token):
    m = _INT.match(token)
    if m:
        digits = m.group(1)
        if digits[:2] in ("0x", "0X"):
            return int(digits, 16)
        return int(digits, 8) if digits.startswith("0") and len(digits) > 1 else int(digits)
    m = _FLOAT.match(token)
    if m:
        return float(m.group(1))
    return None


_SAFE_NODES = (ast.Expression, ast.BoolOp, ast.BinOp, ast.UnaryOp, ast.Compare, ast.Constant,
               ast.And, ast.Or, ast.Not, ast.Invert, ast.USub, ast.UAdd, ast.Add, ast.Sub,
               ast.Mult, ast.FloorDiv, ast.Mod, ast.LShift, ast.RShift, ast.BitOr, ast.BitAnd,
               ast.BitXor, ast.Eq, ast.NotEq, ast.Lt, ast.LtE, ast.Gt, ast.GtE)


def eval_c_expr(expr, lookup, line):
    """Value of an integer or floating C constant expression; ``lookup(name)``
    gives an identifier's value (or raises HeaderError). Casts to scalar types
    (to scalar types, and ``(Name)`` before an operand) are dropped and
    integers do not wrap (``~0u`` is -1 here): the probe compares every value
    with the compiler's."""
    casts = "|".join(sorted((re.escape(k) for k in SCALARS), key=len, reverse=True))
    text = re.sub(r"\(\s*(?:const\s+)?(?:%s)\s*\)" % casts, " ", expr)
    # A cast to a header type, e.g. (MwFormat)2: a parenthesised name right
    # before an operand (a parenthesised constant is followed by an operator).
    text = re.sub(r"\(\s*[A-Za-z_]\w*\s*\)(?=\s*[\w(~])", " ", text)
    out = []
    pos = 0
    token = re.compile(r"\s+"
                       r"|(?P<num>0[xX][0-9a-fA-F]+[uUlL]*|(?:\d+\.\d*|\.\d+|\d+)(?:[eE][-+]?\d+)?[uUlLfF]*)"
                       r"|(?P<id>[A-Za-z_]\w*)|(?P<op>&&|\|\||<<|>>|==|!=|<=|>=|[-+*/%&|^~!<>()])")
    while pos < len(text):
        m = token.match(text, pos)
        if not m:
            raise HeaderError("line %d: cannot evaluate %r" % (line, expr))
        pos = m.end()
        if m.group("num"):
            v = _eval_number(m.group("num"))
            if v is None:
                raise HeaderError("line %d: bad number %r in %r" % (line, m.group("num"), expr))
            out.append(repr(v))
        elif m.group("id"):
            out.append(repr(lookup(m.group("id"))))
        elif m.group("op"):
            op = m.group("op")
            out.append({"&&": " and ", "||": " or ", "!": " not ", "/": "//"}.get(op, op))
    py = "".join(out)
    try:
        tree = ast.parse(py.strip(), mode="eval")
    except SyntaxError:
        raise HeaderError("line %d: cannot evaluate %r" % (line, expr)) from None
    for node in ast.walk(tree):
        if not isinstance(node, _SAFE_NODES):
            raise HeaderError("line %d: cannot evaluate %r" % (line, expr))
    value = eval(compile(tree, "<header>", "eval"), {"__builtins__": {}})  # noqa: S307 - checked nodes only
    return int(value) if isinstance(value, bool) else value


def preprocess(text):
    """(lines of the active C text with their line numbers, macros in order).
    Each macro is (name, value text, doc lines, line)."""
    text = _strip_block_comments(text.replace("\\\n", " \n"))
    macros = {}        # name -> value text, for conditionals
    defines = []       # (name, value, doc, line) in order
    stack = []         # (this branch active, a branch was taken, parent active)
    active = True
    out = []
    doc = []

    def defined_value(name, line):
        if name in macros:
            v = macros[name]
            n = _eval_number(v.strip()) if v.strip() else 0
            if n is None:
                return eval_c_expr(v, lambda x: defined_value(x, line), line)
            return n
        if name in PREDEFINED:
            return _eval_number(PREDEFINED[name])
        return 0  # C: an unknown identifier in #if is 0

    def condition(expr, line):
        def repl(m):
            name = m.group(1) or m.group(2)
            return "1" if (name in macros or name in PREDEFINED) else "0"
        expr = re.sub(r"\bdefined\s*(?:\(\s*(\w+)\s*\)|(\w+))", repl, expr)
        return bool(eval_c_expr(expr, lambda x: defined_value(x, line), line))

    for lineno, raw in enumerate(text.split("\n"), 1):
        m = _DIRECTIVE.match(raw)
        if not m:
            if active:
                out.append((lineno, raw))
                stripped = raw.strip()
                if stripped.startswith("//"):
                    doc.append(stripped[2:].strip())
                else:
                    doc = []
            continue
        kind, rest = m.group(1), re.sub(r"\s*//.*$", "", m.group(2))
        if kind in ("if", "ifdef", "ifndef"):
            if active:
                if kind == "if":
                    cond = condition(rest, lineno)
                else:
                    cond = (rest in macros or rest in PREDEFINED) == (kind == "ifdef")
            else:
                cond = False
            stack.append((cond, cond, active))
            active = active and cond
        elif kind == "elif":
            if not stack:
                raise HeaderError("line %d: #elif without #if" % lineno)
            _, taken, parent = stack[-1]
            cond = parent and not taken and condition(rest, lineno)
            stack[-1] = (cond, taken or cond, parent)
            active = cond
        elif kind == "else":
            if not stack:
                raise HeaderError("line %d: #else without #if" % lineno)
            _, taken, parent = stack[-1]
            stack[-1] = (parent and not taken, True, parent)
            active = parent and not taken
        elif kind == "endif":
            if not stack:
                raise HeaderError("line %d: #endif without #if" % lineno)
            active = stack.pop()[2]
        elif not active:
            pass
        elif kind == "define":
            dm = re.match(r"(\w+)(\()?\s*(.*)$", rest)
            if not dm:
                raise HeaderError("line %d: bad #define %r" % (lineno, rest))
            name, paren, value = dm.group(1), dm.group(2), dm.group(3).strip()
            if paren:
                if name.startswith("MW_"):
                    raise HeaderError("line %d: function-like macro %s is not supported" % (lineno, name))
                macros[name] = None
            else:
                macros[name] = value
                defines.append((name, value, doc, lineno))
        elif kind == "undef":
            macros.pop(rest, None)
        elif kind == "error":
            raise HeaderError("line %d: #error %s" % (lineno, rest))
        elif kind not in ("include", "pragma", "line"):
            raise HeaderError("line %d: unknown directive #%s" % (lineno, kind))
        doc = []
    if stack:
        raise HeaderError("unterminated #if at the end of the header")
    return out, defines


# ---------------------------------------------------------------------------
# Tokens and declarations.

_TOKEN = re.compile(r"""
    (?P<comment>//[^\n]*)
  | (?P<nl>\n)
  | (?P<ws>[ \t\r\f\v]+)
  | (?P<str>"(?:[^"\\\n]|\\.)*")
  | (?P<num>0[xX][0-9a-fA-F]+[uUlL]*|(?:\d+\.\d*|\.\d+|\d+)(?:[eE][-+]?\d+)?[uUlLfF]*)
  | (?P<id>[A-Za-z_]\w*)
  | (?P<punct>\.\.\.|[{}()\[\];,*=:<>&|^~!+\-/%?.])
""", re.X)


class Tok:
    __slots__ = ("kind", "text", "line", "doc")

    def __init__(self, kind, text, line, doc):
        self.kind, self.text, self.line, self.doc = kind, text, line, doc

    def __repr__(self):
        return "%s@%d" % (self.text, self.line)


def tokenize(lines, drop):
    """Tokens of the active lines; each carries the ``//`` comment lines just
    above it (no blank line between) as ``doc``. Identifiers in ``drop`` (macros
    that expand to nothing, e.g. attributes) are left out."""
    toks = []
    doc = []
    for lineno, line in lines:
        pos = 0
        if not line.strip():
            doc = []  # a blank line ends a comment block
            continue
        while pos < len(line):
            m = _TOKEN.match(line, pos)
            if not m:
                raise HeaderError("line %d: unexpected character %r" % (lineno, line[pos]))
            pos = m.end()
            kind = m.lastgroup
            if kind in ("ws", "nl"):
                continue
            if kind == "comment":
                doc.append(m.group(0)[2:].strip())
                continue
            text = m.group(0)
            if kind == "id" and text in drop:
                continue
            toks.append(Tok(kind, text, lineno, doc))
            doc = []
    return toks


class Field:
    def __init__(self, name, ctype, doc, line):
        self.name, self.ctype, self.doc, self.line = name, ctype, doc, line


class Struct:
    def __init__(self, name, fields, doc, line):
        self.name, self.fields, self.doc, self.line = name, fields, doc, line


class Enum:
    """An enum: members in order as (name, value, doc); ``ctype`` is the C type
    its typedef gives it ("int" for a plain C enum)."""

    def __init__(self, name, members, doc, line):
        self.name, self.members, self.doc, self.line = name, members, doc, line
        self.ctype = "int"


class Function:
    def __init__(self, name, result, params, doc, line):
        self.name, self.result, self.params, self.doc, self.line = name, result, params, doc, line


class Constant:
    def __init__(self, name, value, text, doc, line):
        self.name, self.value, self.text, self.doc, self.line = name, value, text, doc, line


class Header:
    """Everything the generator read, in header order."""

    def __init__(self):
        self.constants, self.enums, self.structs, self.opaque, self.functions = [], [], [], [], []
        self.typedefs = {}   # name -> CType (plain typedefs)
        self.kinds = {}      # type name -> "struct" | "opaque" | "enum" | "typedef"

    def lookup_constant(self, name, line):
        for c in self.constants:
            if c.name == name:
                return c.value
        for e in self.enums:
            for n, v, _ in e.members:
                if n == name:
                    return v
        raise HeaderError("line %d: unknown constant %s" % (line, name))


class Parser:
    def __init__(self, toks, header):
        self.toks, self.i, self.h = toks, 0, header

    def peek(self, k=0):
        """Token ``k`` ahead; past the end an "eof" token (never None)."""
        j = self.i + k
        if 0 <= j < len(self.toks):
            return self.toks[j]
        return Tok("eof", "", self.toks[-1].line if self.toks else 0, [])

    def next(self):
        t = self.peek()
        if t.kind == "eof":
            raise HeaderError("line %d: unexpected end of the header" % t.line)
        self.i += 1
        return t

    def expect(self, text):
        t = self.next()
        if t.text != text:
            raise HeaderError("line %d: expected %r, found %r" % (t.line, text, t.text))
        return t

    def ident(self):
        t = self.next()
        if t.kind != "id":
            raise HeaderError("line %d: expected a name, found %r" % (t.line, t.text))
        return t.text

    def at(self, *texts):
        t = self.peek()
        return t is not None and t.text in texts

    def parse(self):
        while self.peek().kind != "eof":
            self.declaration()
        return self.h

    # type-specifier [qualifiers] ; returns (CType without pointers)
    def base_type(self):
        const = False
        words = []
        tag = None
        keyword = ""
        start = self.peek()
        while True:
            t = self.peek()
            if t is None:
                break
            if t.text in ("const", "volatile"):
                const = const or t.text == "const"
                self.i += 1
            elif t.text in ("struct", "enum"):
                self.i += 1
                keyword, tag = t.text, self.ident()
            elif t.text == "union":
                raise HeaderError("line %d: unions are not supported" % t.line)
            elif t.text in _TYPE_WORDS:
                words.append(t.text)
                self.i += 1
            elif t.kind == "id" and not words and tag is None and (
                    t.text in SCALARS or t.text in self.h.kinds):
                tag = t.text
                self.i += 1
            else:
                break
        if tag is not None and words:
            raise HeaderError("line %d: bad type" % start.line)
        if tag is None and not words:
            if start.kind == "eof":
                raise HeaderError("line %d: unexpected end of the header" % start.line)
            raise HeaderError("line %d: expected a type, found %r" % (start.line, start.text))
        name = tag if tag is not None else _scalar_name(words, start.line)
        if keyword == "struct" and name not in self.h.kinds:
            # `struct X *` before (or without) a declaration of X: C allows
            # it; X becomes opaque unless the header defines it later.
            self.h.kinds[name] = "forward"
        elif name not in SCALARS and name != "void" and name not in self.h.kinds:
            raise HeaderError("line %d: unknown type %s" % (start.line, name))
        return CType(name, const, tag=keyword)

    def declarator(self, base, allow_unnamed=False):
        """Pointers, the name and array dimensions after a base type."""
        ctype = CType(base.base, base.const, tag=base.tag)
        while self.at("*"):
            self.i += 1
            const = False
            while self.at("const", "volatile", "restrict"):
                const = const or self.next().text == "const"
            ctype.pointers.append(const)
        t = self.peek()
        if t is not None and t.text == "(":
            raise HeaderError("line %d: function pointers are not supported" % t.line)
        name = None
        if t is not None and t.kind == "id":
            name = self.ident()
        elif not allow_unnamed:
            raise HeaderError("line %d: expected a name, found %r" % (t.line, t.text))
        while self.at("["):
            self.i += 1
            dim = self.next()
            if dim.kind == "num":
                d = _eval_number(dim.text)
            elif dim.kind == "id":
                self.h.lookup_constant(dim.text, dim.line)
                d = dim.text
            else:
                raise HeaderError("line %d: unsupported array size %r" % (dim.line, dim.text))
            self.expect("]")
            ctype.dims.append(d)
        if self.at(":"):
            raise HeaderError("line %d: bit-fields are not supported" % self.peek().line)
        return name, ctype

    def fields(self, struct_name):
        out = []
        open_brace = self.expect("{")
        while not self.at("}"):
            first = self.peek()
            base = self.base_type()
            while True:
                name, ctype = self.declarator(base)
                out.append(Field(name, ctype, first.doc, first.line))
                if not self.at(","):
                    break
                self.i += 1
            self.expect(";")
        self.expect("}")
        if not out:
            raise HeaderError("line %d: struct %s has no fields" % (open_brace.line, struct_name))
        return out

    def enumerators(self, enum_name):
        """Members (name, value, doc); a value may use earlier members."""
        members, known = [], {}

        def lookup(name, line):
            return known[name] if name in known else self.h.lookup_constant(name, line)

        self.expect("{")
        value = -1
        while not self.at("}"):
            t = self.next()
            if t.kind != "id":
                raise HeaderError("line %d: expected an enumerator of %s, found %r"
                                  % (t.line, enum_name, t.text))
            if self.at("="):
                self.i += 1
                expr = []
                while not self.at(",", "}"):
                    expr.append(self.next().text)
                value = eval_c_expr(" ".join(expr), lambda n: lookup(n, t.line), t.line)
            else:
                value += 1
            if not isinstance(value, int):
                raise HeaderError("line %d: %s = %r is not an integer" % (t.line, t.text, value))
            members.append((t.text, value, t.doc))
            known[t.text] = value
            if self.at(","):
                self.i += 1
        self.expect("}")
        if not members:
            raise HeaderError("line %d: enum %s has no members" % (self.peek(-1).line, enum_name))
        return members

    def _add_enum(self, name, members, doc, line):
        if name in self.h.kinds:
            raise HeaderError("line %d: %s is defined twice" % (line, name))
        self.h.enums.append(Enum(name, members, doc, line))
        self.h.kinds[name] = "enum"

    def declaration(self):
        first = self.peek()
        doc, line = first.doc, first.line
        if first.text == "typedef":
            self.i += 1
            t = self.peek()
            if t.text == "struct" and self.peek(2) is not None and self.peek(1).kind == "id" \
                    and self.peek(2).kind == "id" and self.peek(3) is not None and self.peek(3).text == ";":
                self.i += 1
                tag, name = self.ident(), self.ident()
                self.expect(";")
                if tag != name:
                    raise HeaderError("line %d: typedef struct %s %s: the names differ" % (line, tag, name))
                if self.h.kinds.get(name) not in ("struct", "opaque"):
                    self.h.opaque.append(Struct(name, [], doc, line))
                    self.h.kinds[name] = "opaque"
                return
            if t.text in ("struct", "enum") and (self.peek(1).text == "{" or self.peek(2).text == "{"):
                self.i += 1
                tag = self.ident() if self.peek().kind == "id" else None
                if t.text == "struct":
                    body = self.fields(tag or "?")
                    name = self.ident()
                    self.expect(";")
                    if tag and tag != name:
                        raise HeaderError("line %d: typedef struct %s {...} %s: the names differ"
                                          % (line, tag, name))
                    self._add_struct(name, body, doc, line)
                else:
                    members = self.enumerators(tag or "?")
                    name = self.ident()
                    self.expect(";")
                    if tag and tag != name:
                        raise HeaderError("line %d: typedef enum %s {...} %s: the names differ"
                                          % (line, tag, name))
                    self._add_enum(name, members, doc, line)
                return
            if t.text == "enum" and self.peek(1).kind == "id" and self.peek(2).kind == "id":
                # typedef enum X X; (C23 view of cbindgen's enums)
                self.i += 1
                tag, name = self.ident(), self.ident()
                self.expect(";")
                if tag != name or self.h.kinds.get(name) != "enum":
                    raise HeaderError("line %d: typedef enum %s %s of no such enum" % (line, tag, name))
                return
            base = self.base_type()
            name, ctype = self.declarator(base)
            self.expect(";")
            if self.h.kinds.get(name) == "enum":
                # cbindgen: `enum MwStatus {...};` then `typedef uint32_t MwStatus;`
                if ctype.pointers or ctype.dims or ctype.base not in SCALARS:
                    raise HeaderError("line %d: enum %s as %s" % (line, name, ctype.c()))
                for e in self.h.enums:
                    if e.name == name:
                        e.ctype = ctype.base
                return
            if self.h.kinds.get(name) == "struct" and ctype.base == name:
                return  # typedef struct X X; after the definition
            self.h.typedefs[name] = ctype
            self.h.kinds[name] = "typedef"
            return
        if first.text in ("struct", "enum") and self.peek(1) is not None and self.peek(1).kind == "id":
            nxt = self.peek(2)
            if nxt is not None and nxt.text == "{":
                self.i += 1
                name = self.ident()
                if first.text == "struct":
                    self._add_struct(name, self.fields(name), doc, line)
                else:
                    self._add_enum(name, self.enumerators(name), doc, line)
                self.expect(";")
                return
            if first.text == "struct" and nxt is not None and nxt.text == ";":
                self.i += 2
                name = self.peek(-1).text
                self.i += 1
                if self.h.kinds.get(name) in (None, "forward"):
                    self.h.opaque.append(Struct(name, [], doc, line))
                    self.h.kinds[name] = "opaque"
                return
        if first.text in ("extern", "static", "inline"):
            raise HeaderError("line %d: %r declarations are not supported" % (line, first.text))
        # a function declaration
        base = self.base_type()
        name, result = self.declarator(base)
        if not self.at("("):
            raise HeaderError("line %d: %s: only functions, types and #defines are supported "
                              "(a variable?)" % (line, name))
        self.i += 1
        params = []
        if self.at("void") and self.peek(1).text == ")":
            self.i += 1
        while not self.at(")"):
            if self.at("..."):
                raise HeaderError("line %d: %s is variadic" % (line, name))
            pbase = self.base_type()
            pname, ptype = self.declarator(pbase, allow_unnamed=True)
            if ptype.dims:  # a parameter array is a pointer
                ptype.pointers.append(False)
                ptype.dims = []
            params.append((pname or "arg%d" % len(params), ptype))
            if self.at(","):
                self.i += 1
            elif not self.at(")"):
                t = self.peek()
                raise HeaderError("line %d: unexpected %r in the parameters of %s" % (t.line, t.text, name))
        self.expect(")")
        self.expect(";")
        self.h.functions.append(Function(name, result, params, doc, line))

    def _add_struct(self, name, fields, doc, line):
        if name in self.h.kinds and self.h.kinds[name] not in ("opaque", "forward"):
            raise HeaderError("line %d: %s is defined twice" % (line, name))
        if self.h.kinds.get(name) == "opaque":
            self.h.opaque = [o for o in self.h.opaque if o.name != name]
        self.h.structs.append(Struct(name, fields, doc, line))
        self.h.kinds[name] = "struct"


def parse_header(text):
    """A :class:`Header` from the header's text."""
    lines, defines = preprocess(text)
    h = Header()
    drop = set()
    for name, value, doc, line in defines:
        if not value:
            drop.add(name)  # attribute macros and include guards
            continue
        if name.startswith("MW_"):
            v = eval_c_expr(value, lambda n: h.lookup_constant(n, line), line)
            h.constants.append(Constant(name, v, value, doc, line))
    parser = Parser(tokenize(lines, drop), h)
    parser.parse()
    for name, kind in list(h.kinds.items()):
        if kind == "forward":  # only ever pointed to: an incomplete type
            h.opaque.append(Struct(name, [], [], 0))
            h.kinds[name] = "opaque"
    uses = [(f.ctype, f.line) for st in h.structs for f in st.fields]
    uses += [(t, fn.line) for fn in h.functions for t in [fn.result] + [p for _, p in fn.params]]
    for t, line in uses:
        if h.kinds.get(t.base) == "opaque" and not t.pointers:
            raise HeaderError("line %d: %s is used by value but never defined" % (line, t.base))
    for e in h.enums:
        if e.ctype == "int" and all(v >= 0 for _, v, _ in e.members):
            # A C enum without a fixed type: GCC and Clang make it unsigned
            # int when no member is negative (C11 6.7.2.2p4 leaves it to the
            # implementation).
            e.ctype = "unsigned int"
        if e.ctype not in SCALARS:
            raise HeaderError("line %d: enum %s has no integer type" % (e.line, e.name))
    return h


# ---------------------------------------------------------------------------
# The ctypes module.

def _ctypes_of(h, ctype, where):
    """The ctypes expression of a C type (fields and parameters)."""
    base = ctype.base
    if base in h.typedefs:
        inner = h.typedefs[base]
        return _ctypes_of(h, CType(inner.base, inner.const or ctype.const,
                                   inner.pointers + ctype.pointers, inner.dims + ctype.dims), where)
    levels = list(ctype.pointers)
    if base == "void":
        if not levels:
            expr = "None"
        else:
            expr, levels = "ctypes.c_void_p", levels[1:]
    elif base == "char" and levels and ctype.const:
        expr, levels = "ctypes.c_char_p", levels[1:]   # const char *: text in
    elif base in SCALARS:
        expr = SCALARS[base]
    elif h.kinds.get(base) in ("struct", "opaque", "enum"):
        expr = base
        if h.kinds[base] == "opaque" and not levels:
            raise HeaderError("%s: opaque %s used by value" % (where, base))
    else:
        raise HeaderError("%s: unknown type %s" % (where, base))
    for _ in levels:
        expr = "ctypes.POINTER(%s)" % expr
    for d in reversed(ctype.dims):
        expr = "(%s * %s)" % (expr, d)
    return expr


def _doc_text(doc, indent):
    text = "\n".join(doc).strip()
    text = text.replace("\\", "\\\\").replace('"""', '\\"\\"\\"')
    return ("\n" + indent).join(text.split("\n"))


def _comment(doc, indent=""):
    return "".join("%s#: %s\n" % (indent, line) if line else "%s#:\n" % indent for line in doc)


def _struct_order(h):
    """Structs so that a struct held by value comes after its field types."""
    byname = {s.name: s for s in h.structs}
    done, order = set(), []

    def visit(s, path):
        if s.name in done:
            return
        if s.name in path:
            raise HeaderError("line %d: %s contains itself" % (s.line, s.name))
        for f in s.fields:
            base = f.ctype.base
            if base in byname and not f.ctype.pointers:
                visit(byname[base], path + [s.name])
        done.add(s.name)
        order.append(s)

    for s in h.structs:
        visit(s, [])
    return order


PRELUDE = '''
import ctypes


class Struct(ctypes.Structure):
    """Base of the struct mirrors: ``to_dict()`` and a readable ``repr``."""

    def to_dict(self):
        """The fields as a plain dict (arrays as lists, nested structs as dicts)."""
        return {name: _plain(getattr(self, name)) for name, *_ in self._fields_}

    def __repr__(self):
        return "%s(%s)" % (type(self).__name__, self.to_dict())


def _plain(v):
    if isinstance(v, Struct):
        return v.to_dict()
    if isinstance(v, ctypes.Array):
        return [_plain(x) for x in v]
    return v

'''


def render_module(h, header_name):
    out = ['"""ctypes mirror of %s: generated by tools/gen_ctypes.py, do not edit.\n\n'
           "Regenerate after the header changes (the ctest python_abi_drift fails until\n"
           "then)::\n\n    python3 tools/gen_ctypes.py\n\n"
           "Structs, opaque handles, constants, enums and the prototypes of every function,\n"
           "with the header's documentation. Types are plain ctypes; nothing here loads\n"
           "the library (morphwatt.py does).\n"
           '"""\n' % header_name]
    out.append(PRELUDE)
    out.append("\n# " + "-" * 75 + "\n# Constants (#define).\n\n")
    for c in h.constants:
        out.append(_comment(c.doc))
        out.append("%s = %r\n" % (c.name, c.value))
    out.append("\n#: Every #define, by name.\nCONSTANTS = {\n")
    for c in h.constants:
        out.append('    "%s": %s,\n' % (c.name, c.name))
    out.append("}\n")

    out.append("\n# " + "-" * 75 + "\n# Enums: the C type of each, and its members as constants.\n")
    for e in h.enums:
        out.append("\n" + _comment(e.doc))
        out.append("%s = %s\n" % (e.name, SCALARS[e.ctype]))
        for name, value, doc in e.members:
            out.append(_comment(doc))
            out.append("%s = %r\n" % (name, value))
    out.append("\n#: Every enum's members, by enum name and member name.\nENUMS = {\n")
    for e in h.enums:
        members = "".join('        "%s": %s,\n' % (n, n) for n, _, _ in e.members)
        out.append('    "%s": {\n%s    },\n' % (e.name, members))
    out.append("}\n")

    out.append("\n# " + "-" * 75 + "\n# Opaque handles: incomplete structs, used through pointers only.\n")
    for o in h.opaque:
        doc = _doc_text(o.doc or [o.name + " (only pointed to)."], "    ")
        out.append('\n\nclass %s(ctypes.Structure):\n    """%s"""\n' % (o.name, doc))
    out.append("\n\n# " + "-" * 75 + "\n# Structs, with the header's field order and types.\n")
    emitted = {o.name for o in h.opaque}
    struct_names = {st.name for st in h.structs}
    deferred = []
    for st in _struct_order(h):
        lines = [_doc_text(st.doc or [st.name], "    "), "", "    Fields:", ""]
        for f in st.fields:
            d = " ".join(f.doc).strip()
            item = "- ``%s`` (%s): %s" % (f.name, f.ctype.c(), d)
            lines.extend(textwrap.wrap(_doc_text([item], ""), 95, initial_indent="    ",
                                       subsequent_indent="      ", break_on_hyphens=False))
        body = "\n".join(lines).rstrip()
        fields = [(f.name, _ctypes_of(h, f.ctype, "line %d" % f.line)) for f in st.fields]
        refs = {w for _, e in fields for w in re.findall(r"[A-Za-z_]\w*", e)} & struct_names
        out.append('\n\nclass %s(Struct):\n    """%s\n    """\n' % (st.name, body))
        field_lines = "".join('        ("%s", %s),\n' % fe for fe in fields)
        if refs <= emitted:
            out.append("    _fields_ = [\n%s    ]\n" % field_lines)
        else:  # points to a struct defined later (or to itself)
            deferred.append("%s._fields_ = [\n%s]\n" % (st.name, field_lines.replace("        (", "    (")))
        emitted.add(st.name)
    if deferred:
        out.append("\n\n# Fields that point to structs defined after them.\n" + "".join(deferred))
    out.append("\n\n#: Every struct with fields, in header order.\nSTRUCTS = (\n%s)\n"
               % "".join("    %s,\n" % st.name for st in h.structs))
    out.append("\n#: Every opaque handle type, in header order.\nOPAQUE = (\n%s)\n"
               % "".join("    %s,\n" % o.name for o in h.opaque))

    out.append("\n# " + "-" * 75 + "\n# Functions: name -> (restype, argtypes, parameter names).\n\n")
    out.append("PROTOTYPES = {\n")
    for f in h.functions:
        where = "line %d (%s)" % (f.line, f.name)
        c_decl = "%s(%s)" % (f.result.c(f.name), ", ".join(t.c(n) for n, t in f.params) or "void")
        summary = []
        for line in f.doc:  # the first paragraph of the function's documentation
            if not line:
                break
            summary.append(line)
        out.append(_comment(summary, "    "))
        for line in _wrap(c_decl, 72):
            out.append("    # %s\n" % line)
        res = _ctypes_of(h, f.result, where)
        args = [_ctypes_of(h, t, where) for _, t in f.params]
        names = "".join('"%s", ' % n for n, _ in f.params)
        names = "(%s)" % (names.rstrip(" ") if len(f.params) == 1 else names.rstrip(", "))
        one = '    "%s": (%s, [%s], %s),' % (f.name, res, ", ".join(args), names)
        if len(one) <= 99:
            out.append(one + "\n")
        else:
            out.append('    "%s": (\n        %s,\n        [\n' % (f.name, res))
            out.extend("            %s,\n" % a for a in args)
            out.append("        ],\n        %s,\n    ),\n" % names)
    out.append("}\n")
    return "".join(out)


def _wrap(text, width):
    """``text`` split at ", " into lines of at most ``width`` (where possible)."""
    lines, cur = [], ""
    for part in text.split(", "):
        piece = part if not cur else cur + ", " + part
        if len(piece) > width and cur:
            lines.append(cur + ",")
            cur = "    " + part
        else:
            cur = piece
    lines.append(cur)
    return lines


# ---------------------------------------------------------------------------
# The probe.

PROBE_CXX = r'''
#ifdef __cplusplus
#include <string>
#include <type_traits>
#if defined(__GNUC__)
/* decltype(&f) of a function marked warn_unused_result drops the attribute. */
#pragma GCC diagnostic ignored "-Wignored-attributes"
#endif
/* The name of a struct or opaque type of the header; a type the generator did
   not see has no specialisation, so the probe does not compile. */
template <class T> struct mw_name;
%(names)s
/* A type as sizes and kinds, after the C view: enums as their underlying
   type, const dropped (ctypes has none). v void, b bool, c char, i/u + size
   signed/unsigned integers, f + size floating point, P pointer to, S + name a
   struct. */
template <class T> std::string mw_code()
{
    typedef typename std::remove_cv<T>::type U;
    if constexpr (std::is_void<U>::value) return "v";
    else if constexpr (std::is_pointer<U>::value)
        return "P" + mw_code<typename std::remove_pointer<U>::type>();
    else if constexpr (std::is_enum<U>::value) return mw_code<typename std::underlying_type<U>::type>();
    else if constexpr (std::is_same<U, bool>::value) return "b";
    else if constexpr (std::is_same<U, char>::value) return "c";
    else if constexpr (std::is_integral<U>::value)
        return (std::is_signed<U>::value ? "i" : "u") + std::to_string(sizeof(U));
    else if constexpr (std::is_floating_point<U>::value) return "f" + std::to_string(sizeof(U));
    else return std::string("S") + mw_name<U>::get();
}
template <class F> struct mw_sig;
template <class R, class... A> struct mw_sig<R (*)(A...)> {
    static std::string get()
    {
        std::string s = mw_code<R>();
        ((s += " " + mw_code<A>()), ...);
        return s;
    }
};
#define MW_FN(f) printf("fn %%s %%s\n", #f, mw_sig<decltype(&f)>::get().c_str())
#endif
'''


def render_probe(h, include):
    """C source (valid C11 and C++17) printing the layout the compiler gives
    the header: one line per item (see the module docstring)."""
    out = ["/* Probe of %s for the ctypes mirror: generated by tools/gen_ctypes.py --probe. */\n" % include,
           "#include <stddef.h>\n#include <stdio.h>\n#include \"%s\"\n" % include,
           "#ifdef __cplusplus\n#define MW_ALIGNOF(T) alignof(T)\n"
           "#else\n#define MW_ALIGNOF(T) _Alignof(T)\n#endif\n"]
    names = "".join('template <> struct mw_name<%s> { static const char *get() { return "%s"; } };\n'
                    % (s.name, s.name) for s in h.opaque + h.structs)
    out.append(PROBE_CXX % {"names": names})

    def value(label, name, v):
        if isinstance(v, float):
            return '    printf("%s %%.17g\\n", (double)(%s));\n' % (label, name)
        if v > 2 ** 63 - 1:
            return '    printf("%s %%llu\\n", (unsigned long long)(%s));\n' % (label, name)
        return '    printf("%s %%lld\\n", (long long)(%s));\n' % (label, name)

    out.append("int main(void)\n{\n")
    for c in h.constants:
        out.append(value("const " + c.name, c.name, c.value))
    for e in h.enums:
        out.append('    printf("enum %s %%zu %%zu\\n", sizeof(%s), MW_ALIGNOF(%s));\n'
                   % (e.name, e.name, e.name))
        for name, v, _ in e.members:
            out.append(value("member %s %s" % (e.name, name), name, v))
    for s in h.structs:
        out.append('    printf("struct %s %%zu %%zu\\n", sizeof(struct %s), MW_ALIGNOF(struct %s));\n'
                   % (s.name, s.name, s.name))
        for f in s.fields:
            out.append('    printf("field %s %s %%zu %%zu\\n", offsetof(struct %s, %s),\n'
                       '           sizeof(((struct %s *)0)->%s));\n'
                       % (s.name, f.name, s.name, f.name, s.name, f.name))
    out.append("#ifdef __cplusplus\n")
    for f in h.functions:
        out.append("    MW_FN(%s);\n" % f.name)
    out.append("#endif\n    return 0;\n}\n")
    return "".join(out)


def signature_code(t):
    """The probe's code of a ctypes type (or None for void): see PROBE_CXX."""
    import ctypes
    if t is None:
        return "v"
    if t is ctypes.c_void_p:
        return "Pv"
    if t is ctypes.c_char_p:
        return "Pc"
    if t is ctypes.c_bool:
        return "b"
    if t is ctypes.c_char:
        return "c"
    if isinstance(t, type) and issubclass(t, ctypes._Pointer):
        return "P" + signature_code(t._type_)
    if isinstance(t, type) and issubclass(t, ctypes.Structure):
        return "S" + t.__name__
    if isinstance(t, type) and issubclass(t, ctypes._SimpleCData):
        code = t._type_
        size = str(ctypes.sizeof(t))
        if code in "fdg":
            return "f" + size
        if code in "bhilq":
            return "i" + size
        if code in "BHILQ":
            return "u" + size
    raise ValueError("no probe code for %r" % (t,))


# ---------------------------------------------------------------------------

def generate(header_path=HEADER):
    with open(header_path, encoding="utf-8") as f:
        text = f.read()
    return render_module(parse_header(text), os.path.relpath(header_path, ROOT).replace(os.sep, "/"))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--header", default=HEADER, help="the C header (default include/morphwatt.h)")
    ap.add_argument("--out", default=MODULE, help="the module to write or check")
    ap.add_argument("--check", action="store_true", help="only compare --out with the header's mirror")
    ap.add_argument("--probe", metavar="FILE.c", help="write the C probe of --header to FILE.c")
    args = ap.parse_args(argv)
    try:
        with open(args.header, encoding="utf-8") as f:
            h = parse_header(f.read())
    except HeaderError as e:
        print("gen_ctypes: %s: %s" % (args.header, e), file=sys.stderr)
        return 1
    if args.probe:
        with open(args.probe, "w", encoding="utf-8") as f:
            f.write(render_probe(h, os.path.basename(args.header)))
        return 0
    name = os.path.relpath(os.path.abspath(args.header), ROOT).replace(os.sep, "/")
    fresh = render_module(h, name)
    if args.check:
        try:
            with open(args.out, encoding="utf-8") as f:
                old = f.read()
        except OSError:
            old = None
        if old == fresh:
            print("gen_ctypes: %s is up to date with %s (%d structs, %d opaque types, %d enums, "
                  "%d constants, %d functions)" % (args.out, name, len(h.structs), len(h.opaque),
                                                   len(h.enums), len(h.constants), len(h.functions)))
            return 0
        import difflib
        diff = list(difflib.unified_diff((old or "").splitlines(), fresh.splitlines(),
                                         args.out, "generated from " + name, lineterm="", n=1))
        print("\n".join(diff[:60]), file=sys.stderr)
        print("gen_ctypes: %s is %s the header %s: run `python3 tools/gen_ctypes.py` and commit it"
              % (args.out, "missing for" if old is None else "out of date with", name), file=sys.stderr)
        return 1
    with open(args.out, "w", encoding="utf-8") as f:
        f.write(fresh)
    print("gen_ctypes: wrote %s (%d structs, %d opaque types, %d enums, %d constants, %d functions)"
          % (args.out, len(h.structs), len(h.opaque), len(h.enums), len(h.constants), len(h.functions)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
