"""C code of CasADi SX functions, split into small C functions.

CasADi's own code generator writes an SX function as **one** C function with one local
variable per work-vector slot, which gcc compiles slowly (docs/benchmarks.md, "Compiled
derivatives"). :func:`c_source` writes the same instructions as a sequence of
:data:`CHUNK`-instruction C functions: a value used only inside its chunk is a local, a value
used later lives in the work vector ``w``; both keep CasADi's slot numbers (``a12``,
``w[12]``), so that values alive at the same time never share one and the code touches as
little memory as CasADi's. The file exports CasADi's external-function interface (``NAME``,
``NAME_n_in``, ``NAME_sparsity_in``, ``NAME_work``, ...), so ``casadi.external(NAME, library)``
loads it. :mod:`planner.codegen` compiles it and caches the libraries.

This module imports only casadi and the standard library.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import casadi as ca

#: Instructions per C function of the generated code.
CHUNK = 500

#: C expressions of CasADi's scalar operations ({0}, {1}: operand names, never expressions).
_OPERATIONS: dict[int, str] = {
    ca.OP_ASSIGN: "{0}",
    ca.OP_ADD: "{0}+{1}",
    ca.OP_SUB: "{0}-{1}",
    ca.OP_MUL: "{0}*{1}",
    ca.OP_DIV: "{0}/{1}",
    ca.OP_NEG: "-{0}",
    ca.OP_TWICE: "2.*{0}",
    ca.OP_SQ: "{0}*{0}",
    ca.OP_INV: "1./{0}",
    ca.OP_SQRT: "sqrt({0})",
    ca.OP_EXP: "exp({0})",
    ca.OP_LOG: "log({0})",
    ca.OP_POW: "pow({0},{1})",
    ca.OP_CONSTPOW: "pow({0},{1})",
    ca.OP_SIN: "sin({0})",
    ca.OP_COS: "cos({0})",
    ca.OP_TAN: "tan({0})",
    ca.OP_ASIN: "asin({0})",
    ca.OP_ACOS: "acos({0})",
    ca.OP_ATAN: "atan({0})",
    ca.OP_ATAN2: "atan2({0},{1})",
    ca.OP_SINH: "sinh({0})",
    ca.OP_COSH: "cosh({0})",
    ca.OP_TANH: "tanh({0})",
    ca.OP_ASINH: "asinh({0})",
    ca.OP_ACOSH: "acosh({0})",
    ca.OP_ATANH: "atanh({0})",
    ca.OP_ERF: "erf({0})",
    ca.OP_LOG1P: "log1p({0})",
    ca.OP_EXPM1: "expm1({0})",
    ca.OP_FABS: "fabs({0})",
    ca.OP_FLOOR: "floor({0})",
    ca.OP_CEIL: "ceil({0})",
    ca.OP_FMIN: "fmin({0},{1})",
    ca.OP_FMAX: "fmax({0},{1})",
    ca.OP_FMOD: "fmod({0},{1})",
    ca.OP_HYPOT: "hypot({0},{1})",
    ca.OP_COPYSIGN: "copysign({0},{1})",
    ca.OP_SIGN: "({0}<0?-1.:{0}>0?1.:{0})",
    ca.OP_LT: "{0}<{1}",
    ca.OP_LE: "{0}<={1}",
    ca.OP_EQ: "{0}=={1}",
    ca.OP_NE: "{0}!={1}",
    ca.OP_NOT: "!{0}",
    ca.OP_AND: "{0}&&{1}",
    ca.OP_OR: "{0}||{1}",
    ca.OP_IF_ELSE_ZERO: "{0}?{1}:0.",
}

_HEADER = """#include <math.h>
typedef double casadi_real;
typedef long long int casadi_int;
#define EXPORT __attribute__((visibility("default")))
"""


def _literal(value: float) -> str:
    """A C literal of ``value`` (exact: hexadecimal floating point)."""
    if math.isnan(value):
        return "NAN"
    if math.isinf(value):
        return "INFINITY" if value > 0 else "-INFINITY"
    return float(value).hex()


def _sparsity(sp: ca.Sparsity) -> str:
    """CasADi's external sparsity format: nrow, ncol, column starts, row indices."""
    return ", ".join(str(i) for i in [sp.size1(), sp.size2(), *sp.colind(), *sp.row()])


class UnsupportedFunction(ValueError):
    """An SX function with an operation :func:`c_source` does not write (a call, a parameter)."""


def _chunks(fn: ca.Function, name: str, chunk: int) -> list[str]:
    """C functions ``static void NAME_cI(arg, res, w)``, each running ``chunk`` instructions."""
    n = fn.n_instructions()
    ops = [fn.instruction_id(k) for k in range(n)]
    ins = [fn.instruction_input(k) for k in range(n)]
    outs = [fn.instruction_output(k) for k in range(n)]
    # values in SSA form: value k is the output of instruction k; operands[k]: values read
    slot_value: dict[int, int] = {}
    operands: list[list[int]] = []
    last_chunk = [-1] * n  # last chunk reading each value
    for k, op in enumerate(ops):
        if op in (ca.OP_INPUT, ca.OP_CONST):
            read = []
        elif op == ca.OP_OUTPUT or op in _OPERATIONS:
            read = [slot_value[s] for s in ins[k]]
        else:
            raise UnsupportedFunction(f"{fn.name()}: operation {op} has no C form here")
        operands.append(read)
        for v in read:
            last_chunk[v] = k // chunk
        if op != ca.OP_OUTPUT:
            slot_value[outs[k][0]] = k

    def ref(v: int) -> str:
        return f"a{outs[v][0]}" if last_chunk[v] <= v // chunk else f"w[{outs[v][0]}]"

    functions = []
    for start in range(0, n, chunk):
        lines, local = [], set()
        for k in range(start, min(start + chunk, n)):
            op = ops[k]
            if op == ca.OP_OUTPUT:
                i, nz = outs[k]
                lines.append(f"if (res[{i}]) res[{i}][{nz}] = {ref(operands[k][0])};")
                continue
            if op == ca.OP_INPUT:
                i, nz = ins[k]
                expr = f"arg[{i}] ? arg[{i}][{nz}] : 0."
            elif op == ca.OP_CONST:
                expr = _literal(fn.instruction_constant(k))
            else:
                expr = _OPERATIONS[op].format(*(ref(v) for v in operands[k]))
            if last_chunk[k] < 0:
                continue  # never read (CasADi drops such values too)
            target = ref(k)
            if target[0] == "a":
                local.add(target)
            lines.append(f"{target} = {expr};")
        names = sorted(local)
        declarations = [f"casadi_real {', '.join(names[i:i + 12])};" for i in range(0, len(names), 12)]
        body = "\n  ".join(declarations + lines)
        functions.append(
            f"static void {name}_c{start // chunk}(const casadi_real** arg, casadi_real** res, "
            f"casadi_real* restrict w) {{\n  {body}\n}}\n"
        )
    return functions


def c_source(functions: Sequence[ca.Function], chunk: int = CHUNK, tag: str = "") -> str:
    """One C file exporting every SX function of ``functions`` under its own name (CasADi's
    external interface), each split into functions of ``chunk`` instructions. ``tag`` is
    returned by the exported ``cwc_codegen_tag()`` (the cache key, checked when loading).

    Raises :class:`UnsupportedFunction` for an operation without a C form here."""
    parts = [_HEADER, f'EXPORT const char* cwc_codegen_tag(void) {{ return "{tag}"; }}\n']
    for fn in functions:
        name = fn.name()
        chunks = _chunks(fn, name, chunk)
        parts.extend(chunks)
        calls = "\n  ".join(f"{name}_c{i}(arg, res, w);" for i in range(len(chunks)))
        sparsity_in = "\n".join(
            f"static const casadi_int {name}_si{i}[] = {{{_sparsity(fn.sparsity_in(i))}}};"
            for i in range(fn.n_in())
        )
        sparsity_out = "\n".join(
            f"static const casadi_int {name}_so{i}[] = {{{_sparsity(fn.sparsity_out(i))}}};"
            for i in range(fn.n_out())
        )
        cases_in = " ".join(f"case {i}: return {name}_si{i};" for i in range(fn.n_in()))
        cases_out = " ".join(f"case {i}: return {name}_so{i};" for i in range(fn.n_out()))
        parts.append(
            f"""{sparsity_in}
{sparsity_out}
EXPORT int {name}(const casadi_real** arg, casadi_real** res, casadi_int* iw, casadi_real* w, int mem) {{
  {calls}
  return 0;
}}
EXPORT casadi_int {name}_n_in(void) {{ return {fn.n_in()}; }}
EXPORT casadi_int {name}_n_out(void) {{ return {fn.n_out()}; }}
EXPORT const casadi_int* {name}_sparsity_in(casadi_int i) {{
  switch (i) {{ {cases_in} default: return 0; }}
}}
EXPORT const casadi_int* {name}_sparsity_out(casadi_int i) {{
  switch (i) {{ {cases_out} default: return 0; }}
}}
EXPORT int {name}_work(casadi_int* sz_arg, casadi_int* sz_res, casadi_int* sz_iw, casadi_int* sz_w) {{
  if (sz_arg) *sz_arg = {fn.n_in()};
  if (sz_res) *sz_res = {fn.n_out()};
  if (sz_iw) *sz_iw = 0;
  if (sz_w) *sz_w = {max(fn.sz_w(), 1)};
  return 0;
}}
"""
        )
    return "\n".join(parts)
