"""The ctypes mirror of the C ABI (plugins/freecad/_morphwatt_abi.py, made by
tools/gen_ctypes.py) checked against what a C and a C++ compiler make of
include/morphwatt.h. Plain Python 3 (no FreeCAD):

    CC=cc CXX=c++ MORPHWATT_LIB=target/release/libmorphwatt.so \
    python3 plugins/freecad/tests/test_abi.py

1. The probe (tools/gen_ctypes.py --probe), compiled as C11 and as C++17
   against the header and run, prints sizeof and alignment of every struct
   and enum type, offsetof and sizeof of every field, the value of every
   constant and enum member and (C++) every function's signature as sizes and
   kinds; each must equal the mirror's (ctypes.sizeof, ctypes.alignment,
   Field.offset and .size, the module's values, PROTOTYPES). Seven wrong
   mirrors made from the committed one (a size_t field as uint32_t, a field
   left out, a bool as int, a pointer argument by value, a handle of another
   type, a constant off by one, an enum of another size) must each disagree
   with the probe.
2. What the mirror covers is counted independently of the generator's parser:
   the header's struct, opaque, #define, enum-member and function names found
   by plain regular expressions, and the mw_ functions the library exports
   (nm -D, when MORPHWATT_LIB is set).
3. The generator on a synthetic header with every shape it supports and
   cbindgen may write after an ABI change (C enums with implicit and computed
   values, cbindgen's fixed-type enums, enum-typed fields, nested and
   forward-referenced structs, self-pointers, 2-D arrays sized by a constant,
   byte buffers, a struct returned by value, unsigned 64-bit constants): its
   mirror against its probe as in 1. And every shape it refuses (function
   pointers, unions, bit-fields, variadic functions, function-like MW_
   macros, variables, unknown types, a header cut short) fails with the
   line named; 200 damaged copies of the real header give a result or that
   error, never another exception.

The drift of the committed mirror against the header is the ctest
python_abi_drift (tools/gen_ctypes.py --check). Prints
"MORPHWATT_ABI_TEST PASS (N checks)" last; exits 1 on any failure.
"""

import ctypes
import importlib.util
import os
import re
import shutil
import subprocess
import sys
import tempfile

_HERE = os.path.dirname(os.path.abspath(__file__))
PLUGIN = os.path.dirname(_HERE)
REPO = os.path.normpath(os.path.join(PLUGIN, "..", ".."))
HEADER = os.path.join(REPO, "include", "morphwatt.h")
MIRROR = os.path.join(PLUGIN, "_morphwatt_abi.py")
sys.path.insert(0, os.path.join(REPO, "tools"))

import gen_ctypes  # noqa: E402

_failures = []
_checks = [0]


def check(cond, what):
    _checks[0] += 1
    print("MORPHWATT_ABI_TEST %s %s" % ("ok  " if cond else "FAIL", what))
    if not cond:
        _failures.append(what)
    return cond


def load_module(path, name):
    spec = importlib.util.spec_from_file_location(name, path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def compiler(var, names):
    """The compiler named by $var, else the first of ``names`` on PATH."""
    env = os.environ.get(var)
    if env:
        return env
    for n in names:
        if shutil.which(n):
            return n
    raise SystemExit("test_abi: no %s compiler (set %s; tried %s)" % (var, var, ", ".join(names)))


CC = None
CXX = None


def run_probe(header, tmp, tag):
    """{"c": lines, "c++": lines} of the probe of ``header`` built both ways."""
    probe = os.path.join(tmp, "probe_%s.c" % tag)
    with open(header, encoding="utf-8") as f:
        h = gen_ctypes.parse_header(f.read())
    with open(probe, "w", encoding="utf-8") as f:
        f.write(gen_ctypes.render_probe(h, os.path.basename(header)))
    inc = os.path.dirname(os.path.abspath(header))
    out = {}
    for lang, cmd in (("c", [CC, "-std=c11"]), ("c++", [CXX, "-std=c++17", "-x", "c++"])):
        exe = os.path.join(tmp, "probe_%s_%s" % (tag, lang.replace("+", "x")))
        build = subprocess.run(cmd + ["-Wall", "-Wextra", "-Werror", "-pedantic", "-I", inc, probe,
                                      "-o", exe], capture_output=True, text=True)
        if not check(build.returncode == 0, "%s: the probe compiles as %s (%s)"
                     % (tag, lang, build.stderr.strip()[-2000:])):
            out[lang] = []
            continue
        ran = subprocess.run([exe], capture_output=True, text=True)
        check(ran.returncode == 0, "%s: the %s probe runs" % (tag, lang))
        out[lang] = ran.stdout.splitlines()
    return h, out


def number(text):
    return float(text) if any(c in text for c in ".eEn") else int(text)


def compare(mod, lines):
    """The probe's ``lines`` against the mirror module ``mod``: (what was
    seen, the disagreements)."""
    seen = {"const": set(), "member": set(), "struct": set(), "field": set(), "enum": set(), "fn": set()}
    bad = []
    for line in lines:
        kind, rest = line.split(" ", 1)
        parts = rest.split()
        if kind == "const":
            name, v = parts[0], number(parts[1])
            if mod.CONSTANTS.get(name, object()) != v:
                bad.append("constant %s = %r in C, %r in the mirror" % (name, v, mod.CONSTANTS.get(name)))
            seen["const"].add(name)
        elif kind == "enum":
            name, size, align = parts[0], int(parts[1]), int(parts[2])
            t = getattr(mod, name, None)
            if t is None or (ctypes.sizeof(t), ctypes.alignment(t)) != (size, align):
                bad.append("enum %s: size/alignment %d/%d in C, %s in the mirror" % (
                    name, size, align, None if t is None else (ctypes.sizeof(t), ctypes.alignment(t))))
            seen["enum"].add(name)
        elif kind == "member":
            enum, name, v = parts[0], parts[1], number(parts[2])
            if mod.ENUMS.get(enum, {}).get(name) != v or getattr(mod, name, None) != v:
                bad.append("%s.%s = %r in C, %r in the mirror" % (enum, name, v,
                                                               mod.ENUMS.get(enum, {}).get(name)))
            seen["member"].add(name)
        elif kind == "struct":
            name, size, align = parts[0], int(parts[1]), int(parts[2])
            t = getattr(mod, name, None)
            got = None if t is None else (ctypes.sizeof(t), ctypes.alignment(t))
            if got != (size, align):
                bad.append("struct %s: sizeof/alignment %d/%d in C, %s in the mirror"
                           % (name, size, align, got))
            seen["struct"].add(name)
        elif kind == "field":
            sname, fname, off, size = parts[0], parts[1], int(parts[2]), int(parts[3])
            d = getattr(getattr(mod, sname, None), fname, None)
            got = None if d is None else (d.offset, d.size)
            if got != (off, size):
                bad.append("%s.%s: offset/size %d/%d in C, %s in the mirror" % (sname, fname, off, size, got))
            seen["field"].add((sname, fname))
        elif kind == "fn":
            name, sig = parts[0], " ".join(parts[1:])
            proto = mod.PROTOTYPES.get(name)
            mine = None if proto is None else " ".join(
                [gen_ctypes.signature_code(proto[0])] + [gen_ctypes.signature_code(a) for a in proto[1]])
            if mine != sig:
                bad.append("%s: %s in C++, %s in the mirror" % (name, sig, mine))
            seen["fn"].add(name)
        else:
            bad.append("unknown probe line %r" % line)
    return seen, bad


def covered(mod, seen, tag, lang):
    """Every item of the mirror was probed (nothing compared by omission)."""
    want = {
        "const": set(mod.CONSTANTS),
        "member": {n for members in mod.ENUMS.values() for n in members},
        "enum": set(mod.ENUMS),
        "struct": {s.__name__ for s in mod.STRUCTS},
        "field": {(s.__name__, f[0]) for s in mod.STRUCTS for f in s._fields_},
    }
    if lang == "c++":
        want["fn"] = set(mod.PROTOTYPES)
    missing = {k: sorted(v - seen[k])[:5] for k, v in want.items() if v - seen[k]}
    check(not missing, "%s (%s): every constant, enum, struct, field%s of the mirror was probed%s"
          % (tag, lang, " and function" if lang == "c++" else "",
             " (missing %s)" % missing if missing else ""))


def probe_against_mirror(header, mod, tmp, tag):
    """Returns the probe's output lines per language."""
    _h, out = run_probe(header, tmp, tag)
    for lang in ("c", "c++"):
        if out.get(lang):
            seen, bad = compare(mod, out[lang])
            check(not bad, "%s (%s): the probe's %d lines agree with the mirror%s"
                  % (tag, lang, len(out[lang]), "".join("\n    " + b for b in bad[:20])))
            covered(mod, seen, tag, lang)
    return out


def _after(marker, pattern, repl):
    """A mutation: the first match of ``pattern`` after ``marker`` replaced by
    ``repl`` (as for re.sub); None when nothing matches."""
    def mutate(text):
        head, sep, tail = text.partition(marker)
        tail, n = re.subn(pattern, repl, tail, count=1, flags=re.M)
        return head + sep + tail if sep and n else None
    return mutate


#: Wrong mirrors the comparison must catch: (what, mutation of the mirror's text).
MUTATIONS = (
    ("a size_t field as uint32_t", _after("# Structs", r'\("(\w+)", ctypes\.c_size_t\)',
                                          r'("\1", ctypes.c_uint32)')),
    ("a struct's last field left out", _after("# Structs", r"(    _fields_ = \[\n(?:        \(.*\),\n)+?)"
                                              r"        \(.*\),\n(    \])", r"\1\2")),
    ("a bool field as int", _after("# Structs", r'\("(\w+)", ctypes\.c_bool\)', r'("\1", ctypes.c_int)')),
    ("a pointer argument by value", _after("PROTOTYPES = {", r"ctypes\.POINTER\(ctypes\.c_double\)",
                                           "ctypes.c_double")),
    ("a handle pointer of another type",
     _after("PROTOTYPES = {", r"ctypes\.POINTER\(%s\)" % "MwMesh", "ctypes.POINTER(MwRig)")),
    ("a constant off by one", _after("# Constants", r"^(MW_\w+) = (\d+)$",
                                     lambda m: "%s = %d" % (m.group(1), int(m.group(2)) + 1))),
    ("an enum of another size", _after("# Enums", r"^(Mw\w+) = ctypes\.c_u?int(32|16|8)$",
                                       r"\1 = ctypes.c_uint64")),
)


def check_detects_mutations(out, tmp):
    """Each wrong mirror of MUTATIONS disagrees with the probe's output (the
    comparison can fail)."""
    with open(MIRROR, encoding="utf-8") as f:
        text = f.read()
    for k, (what, mutate) in enumerate(MUTATIONS):
        wrong = mutate(text)
        if not check(wrong is not None and wrong != text, "mutation %r applies to the mirror" % what):
            continue
        path = os.path.join(tmp, "mutant_%d.py" % k)
        with open(path, "w", encoding="utf-8") as f:
            f.write(wrong)
        mod = load_module(path, "mutant_%d" % k)
        bad = []
        for lang in ("c", "c++"):
            bad += compare(mod, out.get(lang, []))[1]
        check(bad, "the probe catches %s (%s)" % (what, bad[:1]))


# ---------------------------------------------------------------------------

def header_names(text):
    """Names declared in a cbindgen header, by plain regular expressions (not
    the generator's parser)."""
    text = re.sub(r"/\*.*?\*/", "", text, flags=re.S)
    code = "\n".join(l for l in text.splitlines() if not l.lstrip().startswith("//"))
    defines = {}
    for name, value in re.findall(r"^\s*#\s*define\s+(MW_\w+)[ \t]+(\S.*)$", code, re.M):
        defines[name] = value
    return {
        "structs": set(re.findall(r"^(?:typedef )?struct (\w+) \{", code, re.M)),
        "opaque": set(re.findall(r"^typedef struct (\w+) \1;", code, re.M)),
        "constants": {n for n, v in defines.items() if "__attribute__" not in v},
        "members": set(re.findall(r"^\s+(MW_\w+)\s*(?:=[^,]*)?,", code, re.M)),
        "functions": set(re.findall(r"\b(mw_\w+)\s*\(", code)),
    }


def exported_functions(lib):
    nm = shutil.which("nm")
    if not nm:
        return None
    out = subprocess.run([nm, "-D", "--defined-only", lib], capture_output=True, text=True)
    if out.returncode != 0:
        return None
    return {l.split()[-1] for l in out.stdout.splitlines()
            if len(l.split()) >= 3 and l.split()[1] == "T" and l.split()[-1].startswith("mw_")}


def check_coverage(mod):
    with open(HEADER, encoding="utf-8") as f:
        names = header_names(f.read())
    pairs = (
        ("structs", {s.__name__ for s in mod.STRUCTS}),
        ("opaque", {o.__name__ for o in mod.OPAQUE}),
        ("constants", set(mod.CONSTANTS)),
        ("members", {n for m in mod.ENUMS.values() for n in m}),
        ("functions", set(mod.PROTOTYPES)),
    )
    for what, mine in pairs:
        theirs = names[what]
        check(mine == theirs and theirs,
              "morphwatt.h: the mirror has the header's %d %s (only in the header: %s; only in the "
              "mirror: %s)" % (len(theirs), what, sorted(theirs - mine)[:5], sorted(mine - theirs)[:5]))
    lib = os.environ.get("MORPHWATT_LIB")
    if not lib:
        print("MORPHWATT_ABI_TEST note: MORPHWATT_LIB not set, the exported symbols are not compared")
        return
    exported = exported_functions(lib)
    if check(exported is not None, "nm -D lists the symbols of %s" % lib):
        mine = set(mod.PROTOTYPES)
        check(exported == mine, "%s exports the mirror's %d functions (only exported: %s; only in the "
              "mirror: %s)" % (lib, len(mine), sorted(exported - mine)[:5], sorted(mine - exported)[:5]))
        cdll = ctypes.CDLL(lib)
        for name, (res, args, _names) in mod.PROTOTYPES.items():
            fn = getattr(cdll, name)
            fn.restype, fn.argtypes = res, args
        check(cdll.mw_abi_version() == mod.MW_ABI_VERSION,
              "the library's mw_abi_version() is the mirror's MW_ABI_VERSION %d" % mod.MW_ABI_VERSION)


# ---------------------------------------------------------------------------
# A synthetic header: what the generator must handle beyond today's header.

SYNTHETIC = r"""/* synthetic header for tools/gen_ctypes.py */
#ifndef SYN_H
#define SYN_H
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#if defined(__GNUC__) || defined(__clang__)
#define MW_MUST_USE __attribute__((warn_unused_result))
#else
#define MW_MUST_USE
#endif

// Side of the matrices.
#define MW_DIM 3
#define MW_NEG (-3)
#define MW_HEX 0x10u
#define MW_SHIFT (1u << 4)
#define MW_SCALE 1.5
#define MW_ALL_BITS 18446744073709551615ULL
#define MW_TYPED ((uint32_t)7)
#define MW_PAREN (MW_DIM) * 2
#define MW_AS_ENUM ((MwColor)2)

// A C enum with implicit and computed values.
typedef enum MwColor {
  MW_RED,
  MW_GREEN = 5,
  MW_BLUE,
  MW_MIX = MW_GREEN | 8,
} MwColor;

// cbindgen's enum of a fixed type.
enum MwSmall
#if defined(__cplusplus) || __STDC_VERSION__ >= 202311L
  : uint8_t
#endif // defined(__cplusplus) || __STDC_VERSION__ >= 202311L
 {
  MW_SMALL_A = 0,
  MW_SMALL_B = 200,
};
#ifndef __cplusplus
#if __STDC_VERSION__ >= 202311L
typedef enum MwSmall MwSmall;
#else
typedef uint8_t MwSmall;
#endif // __STDC_VERSION__ >= 202311L
#endif // __cplusplus

enum MwSigned
#if defined(__cplusplus) || __STDC_VERSION__ >= 202311L
  : int64_t
#endif
 {
  MW_SIGNED_LOW = -5,
  MW_SIGNED_HIGH = 5,
};
#ifndef __cplusplus
typedef int64_t MwSigned;
#endif

// An opaque handle.
typedef struct MwHandle MwHandle;

typedef double MwVec3[3];

typedef struct MwInner {
  // A matrix.
  double m[MW_DIM][2];
  MwColor color;
  MwSmall small;
  bool flag;
  MwVec3 at;
} MwInner;

typedef struct MwOuter {
  uint8_t tag;
  struct MwInner inner;
  const char *name;
  struct MwLater *later;
  int64_t big[2];
  struct MwOuter *next;
  MwSigned s;
  struct MwNeverDefined *hidden;
} MwOuter;

typedef struct MwLater {
  float f;
  uint16_t s;
  unsigned char c;
} MwLater;

#ifdef __cplusplus
extern "C" {
#endif // __cplusplus

// Paint.
MW_MUST_USE MwColor mw_syn_paint(struct MwHandle *h, MwColor c, const uint8_t *data, size_t len, uint8_t *out, size_t *needed);

struct MwInner mw_syn_inner(void);

void mw_syn_take(const struct MwOuter *const *list, char *text, void *user, double m[3], void **slot);

unsigned long long mw_syn_count(signed char a, unsigned short b, long c, short d, MwSigned e, int);

#ifdef __cplusplus
}  // extern "C"
#endif  // __cplusplus

#endif /* SYN_H */
"""

REFUSED = (
    ("typedef void (*MwCallback)(int);", "function pointers", 1),
    ("typedef struct MwS {\n  int (*cb)(int);\n} MwS;", "function pointers", 2),
    ("typedef union MwU { int a; float b; } MwU;", "unions", 1),
    ("typedef struct MwB {\n  unsigned a : 3;\n} MwB;", "bit-fields", 2),
    ("int mw_printf(const char *fmt, ...);", "variadic", 1),
    ("#define MW_TWICE(x) ((x) * 2)", "function-like", 1),
    ("extern int mw_counter;", "extern", 1),
    ("int mw_counter;", "a variable", 1),
    ("typedef struct MwV {\n  struct MwNope n;\n} MwV;", "MwNope is used by value", 2),
    ("void mw_f(MwUnknown *p);", "MwUnknown", 1),
    ("#define MW_ODD some_function(3)", "unknown constant some_function", 1),
    ("#define MW_ODD 3 +", "cannot evaluate", 1),
    ("#if 1\nint mw_x(void);\n", "unterminated", None),
    ("typedef struct MwCut {\n  double a;\n", "end of the header", 2),
    ("typedef enum MwE {\n  MW_E_A,", "end of the header", 2),
    ("typedef struct", "end of the header", 1),
)


def check_generator(tmp):
    path = os.path.join(tmp, "synthetic.h")
    with open(path, "w", encoding="utf-8") as f:
        f.write(SYNTHETIC)
    h = gen_ctypes.parse_header(SYNTHETIC)
    code = gen_ctypes.render_module(h, "synthetic.h")
    mod_path = os.path.join(tmp, "synthetic_abi.py")
    with open(mod_path, "w", encoding="utf-8") as f:
        f.write(code)
    mod = load_module(mod_path, "synthetic_abi")
    check(mod.ENUMS["MwColor"] == {"MW_RED": 0, "MW_GREEN": 5, "MW_BLUE": 6, "MW_MIX": 13}
          and mod.MwColor is ctypes.c_uint and mod.MwSmall is ctypes.c_uint8
          and mod.MwSigned is ctypes.c_int64,
          "synthetic: enum values (implicit, computed) and enum types (%s)" % mod.ENUMS)
    check((mod.MW_NEG, mod.MW_HEX, mod.MW_SHIFT, mod.MW_SCALE, mod.MW_ALL_BITS, mod.MW_TYPED,
           mod.MW_PAREN, mod.MW_AS_ENUM) == (-3, 16, 16, 1.5, 2 ** 64 - 1, 7, 6, 2),
          "synthetic: constant expressions, casts and parenthesised constants")
    check([o.__name__ for o in mod.OPAQUE] == ["MwHandle", "MwNeverDefined"],
          "synthetic: opaque types, with the one only pointed to (%s)" % [o.__name__ for o in mod.OPAQUE])
    check(mod.PROTOTYPES["mw_syn_count"][2] == ("a", "b", "c", "d", "e", "arg5")
          and mod.PROTOTYPES["mw_syn_inner"][0] is mod.MwInner,
          "synthetic: parameter names (an unnamed one numbered) and a struct returned by value")
    check("A matrix." in mod.MwInner.__doc__ and "Paint." in code,
          "synthetic: the header's comments become docstrings and comments")
    probe_against_mirror(path, mod, tmp, "synthetic")

    for text, needle, line in REFUSED:
        try:
            gen_ctypes.parse_header(text + "\n")
            check(False, "generator refuses %r (nothing raised)" % text)
        except gen_ctypes.HeaderError as e:
            msg = str(e)
            check(needle in msg and (line is None or ("line %d" % line) in msg),
                  "generator refuses %r: %s" % (text.replace("\n", " "), msg))


def check_damaged_headers():
    """The real header cut at random places, some with a stray token inserted:
    the generator gives a result or a HeaderError, never another exception."""
    import random
    with open(HEADER, encoding="utf-8") as f:
        text = f.read()
    rng = random.Random(15)
    other = []
    for _ in range(200):
        t = text[:rng.randrange(len(text))]
        if rng.random() < 0.5:
            j = rng.randrange(len(t) + 1)
            t = t[:j] + rng.choice(["{", "}", ";", "(", "*", "#if 0\n", "struct ", "x", "["]) + t[j:]
        try:
            gen_ctypes.parse_header(t)
        except gen_ctypes.HeaderError:
            pass
        except Exception as e:  # noqa: BLE001 - what the check looks for
            other.append("%s: %s" % (type(e).__name__, e))
    check(not other, "200 damaged headers: a result or a HeaderError each (%s)" % other[:3])


def main():
    global CC, CXX
    CC = compiler("CC", ["cc", "gcc", "clang"])
    CXX = compiler("CXX", ["c++", "g++", "clang++"])
    tmp = tempfile.mkdtemp(prefix="mw_abi_")
    try:
        mod = load_module(MIRROR, "_morphwatt_abi")
        out = probe_against_mirror(HEADER, mod, tmp, "morphwatt.h")
        check_detects_mutations(out, tmp)
        check_coverage(mod)
        check_generator(tmp)
        check_damaged_headers()
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


main()
if _failures:
    print("MORPHWATT_ABI_TEST FAILED %d of %d checks" % (len(_failures), _checks[0]))
    for f in _failures:
        print("MORPHWATT_ABI_TEST   failed: %s" % f.split("\n")[0])
    sys.exit(1)
print("MORPHWATT_ABI_TEST PASS (%d checks)" % _checks[0])
