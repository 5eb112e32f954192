r"""C99 from a jaxpr, one C variable per array element ("scalarized").

A controller's update is a small, static computation: every array in its jaxpr has a
shape known when it is traced. :func:`emit` walks the jaxpr equation by equation and
gives every element of every value its own ``const`` C variable, so the C performs the
same floating-point operations, in the same order, as the jaxpr it came from:

- elementwise arithmetic, comparisons, selects and the math functions map to the C
  operator or ``<math.h>`` function of the same IEEE semantics (``max``/``min`` through
  a NaN-propagating helper, as XLA's; ``round`` to nearest even by ``rint``;
  ``integer_pow`` by the same binary powering as JAX's lowering);
- structural operations (slices, reshapes, broadcasts, concatenations) only rename
  elements and emit nothing;
- nested jaxprs (``jit``, ``custom_jvp_call``, ``custom_vjp_call``) are inlined; a
  ``cond`` evaluates its branches and selects, which is equal for pure branches;
- identical right-hand sides are computed once, and values no output needs are dropped,
  so the generated function has no unused variable.

Unsupported primitives (loops, gathers, random numbers) raise :class:`UnsupportedOperation`
naming the primitive. The result is equal to XLA's up to XLA's own freedom (it may fuse
a multiply and an add, or evaluate ``sin`` with another polynomial): measured against it
in the tests.
"""

from __future__ import annotations

import dataclasses
import re

import numpy as np
from jax.extend import core as jex_core

#: C operators of the binary elementwise primitives.
_OPERATORS = {
    "add": "+",
    "sub": "-",
    "mul": "*",
    "div": "/",
    "and": "&",
    "or": "|",
    "xor": "^",
    "eq": "==",
    "ne": "!=",
    "lt": "<",
    "le": "<=",
    "gt": ">",
    "ge": ">=",
}
#: <math.h> functions of the unary and binary primitives (``f`` appended for float).
_MATH = {
    "sin": "sin",
    "cos": "cos",
    "tan": "tan",
    "tanh": "tanh",
    "exp": "exp",
    "log": "log",
    "sqrt": "sqrt",
    "floor": "floor",
    "ceil": "ceil",
    "asin": "asin",
    "acos": "acos",
    "atan": "atan",
    "sinh": "sinh",
    "cosh": "cosh",
    "log1p": "log1p",
    "expm1": "expm1",
    "exp2": "exp2",
    "cbrt": "cbrt",
    "pow": "pow",
    "atan2": "atan2",
    "rem": "fmod",
}
#: Primitives that only rename their operand.
_IDENTITY = ("copy", "copy_p", "optimization_barrier")
#: Primitives whose nested jaxpr is inlined, and the parameter holding it.
_CALLS = {
    "jit": "jaxpr",
    "pjit": "jaxpr",
    "closed_call": "call_jaxpr",
    "core_call": "call_jaxpr",
    "custom_jvp_call": "call_jaxpr",
    "custom_vjp_call": "call_jaxpr",
    "custom_vjp_call_jaxpr": "fun_jaxpr",
    "remat": "jaxpr",
    "checkpoint": "jaxpr",
}


class UnsupportedOperation(ValueError):
    """The computation uses an operation the C emitter cannot translate."""


#: C99 types of the integer widths, each at least as wide on every target (``long`` is 32 bits on
#: a Cortex-M).
_INTEGERS = {
    np.dtype(np.int32): "long", np.dtype(np.uint32): "unsigned long",
    np.dtype(np.int64): "long long", np.dtype(np.uint64): "unsigned long long",
}  # fmt: skip
_SUFFIX = {"long": "L", "unsigned long": "UL", "long long": "LL", "unsigned long long": "ULL"}
_BOUNDS = {"long": (-(2**31), 2**31), "unsigned long": (0, 2**32),
           "long long": (-(2**63), 2**63), "unsigned long long": (0, 2**64)}  # fmt: skip
FLOATS = ("double", "float")


def c_type(dtype) -> str:
    """The C type of a JAX element type: float64 -> double, float32 -> float, bool -> int, and
    the 32- and 64-bit integers -> (unsigned) long or long long."""
    dtype = np.dtype(dtype)
    if dtype == np.float64:
        return "double"
    if dtype == np.float32:
        return "float"
    if dtype == np.bool_:
        return "int"
    if dtype in _INTEGERS:
        return _INTEGERS[dtype]
    raise UnsupportedOperation(f"no C type for {dtype.name} values (export computes in float32 or float64)")


def literal(value, ctype: str) -> str:
    """``value`` as a C literal of ``ctype``; exact (the shortest form that reads back as the same
    number), negative ones parenthesized."""
    if ctype == "int":
        return "1" if bool(value) else "0"
    if ctype in _SUFFIX:
        v, suffix = int(value), _SUFFIX[ctype]
        if v == _BOUNDS[ctype][0] and v < 0:  # the most negative: no literal is that wide
            return f"(-{-v - 1}{suffix} - 1{suffix})"
        return f"(-{-v}{suffix})" if v < 0 else f"{v}{suffix}"
    number = np.float32(value) if ctype == "float" else np.float64(value)
    suffix = "f" if ctype == "float" else ""
    if np.isnan(number):
        return "NAN" if ctype == "float" else "((double)NAN)"
    if np.isinf(number):
        text = "INFINITY" if ctype == "float" else "((double)INFINITY)"
        return text if number > 0 else f"(-{text})"
    if number == 0 or 1e-4 <= abs(number) < 1e7:  # readable where it is short: 0.021, 16.0
        text = np.format_float_positional(number, unique=True, trim="0")
    else:
        text = np.format_float_scientific(number, unique=True, trim="0")
    text += suffix
    return f"({text})" if np.signbit(number) else text


@dataclasses.dataclass
class _Line:
    name: str
    ctype: str
    expr: str


_NAME = re.compile(r"\bt\d+\b")


class Emitter:
    """Accumulates the C statements of one function body."""

    def __init__(self):
        self.lines: list[_Line] = []
        self.types: dict[str, str] = {}  # C expression of an element -> its C type
        self._cse: dict[tuple[str, str], str] = {}
        self.helpers: set[str] = set()

    # Elements -----------------------------------------------------------------------------

    def value(self, ctype: str, expr: str) -> str:
        """The name of a new element ``ctype = expr`` (or of the equal one emitted before)."""
        key = (ctype, expr)
        if key not in self._cse:
            name = f"t{len(self.lines)}"
            self.lines.append(_Line(name, ctype, expr))
            self.types[name] = ctype
            self._cse[key] = name
        return self._cse[key]

    def typed(self, expr: str, ctype: str) -> str:
        """Record the C type of an input expression (``y[0]``, a parameter macro)."""
        self.types[expr] = ctype
        return expr

    # The walk ---------------------------------------------------------------------------------

    def run(self, closed_jaxpr, inputs: list[np.ndarray]) -> list[np.ndarray]:
        """Emit ``closed_jaxpr`` applied to ``inputs`` (arrays of C expressions, one per invar);
        return its outputs the same way."""
        jaxpr = closed_jaxpr.jaxpr
        env: dict = {}
        for var, const in zip(jaxpr.constvars, closed_jaxpr.consts, strict=True):
            env[var] = self._constant(np.asarray(const))
        for var, value in zip(jaxpr.invars, inputs, strict=True):
            env[var] = np.asarray(value, dtype=object).reshape(var.aval.shape)
        for eqn in jaxpr.eqns:
            ins = [self._read(env, v) for v in eqn.invars]
            outs = self._equation(eqn, ins)
            for var, out in zip(eqn.outvars, outs, strict=True):
                env[var] = np.asarray(out, dtype=object).reshape(var.aval.shape)
        return [self._read(env, v) for v in jaxpr.outvars]

    def _read(self, env, var) -> np.ndarray:
        if isinstance(var, jex_core.Literal):
            return self._constant(np.asarray(var.val, dtype=var.aval.dtype))
        return env[var]

    def _constant(self, array: np.ndarray) -> np.ndarray:
        ctype = c_type(array.dtype)
        out = np.empty(array.shape, dtype=object)
        for index in np.ndindex(array.shape):
            out[index] = self.typed(literal(array[index], ctype), ctype)
        return out

    def _equation(self, eqn, ins: list[np.ndarray]) -> list[np.ndarray]:
        name = eqn.primitive.name
        params = eqn.params
        out_types = [c_type(v.aval.dtype) for v in eqn.outvars]
        if name in _CALLS:
            inner = params[_CALLS[name]]
            if not isinstance(inner, jex_core.ClosedJaxpr):  # an open jaxpr
                inner = jex_core.ClosedJaxpr(inner, ())
            return self.run(inner, ins)
        if name in _IDENTITY:
            return list(ins)
        if name == "cond":
            return self._cond(ins, params, out_types)
        if name == "split":
            bounds = np.cumsum(params["sizes"])[:-1]
            return np.split(ins[0], bounds, axis=params["axis"])
        shape = eqn.outvars[0].aval.shape if eqn.outvars else ()
        handler = getattr(self, f"_p_{name}", None)
        if handler is not None:
            return [handler(ins, params, out_types[0], shape)]
        if name in _OPERATORS or name in _MATH or name in _UNARY:
            return [self._elementwise(name, ins, out_types[0], shape)]
        raise UnsupportedOperation(f"cannot export the operation {name!r} to C")

    # Elementwise ------------------------------------------------------------------------------

    def _elementwise(self, name, ins, ctype, shape) -> np.ndarray:
        arrays = [np.broadcast_to(a, shape) for a in ins]
        out = np.empty(shape, dtype=object)
        for index in np.ndindex(shape):
            out[index] = self.value(ctype, self._scalar(name, [a[index] for a in arrays], ctype))
        return out

    def _scalar(self, name: str, args: list[str], ctype: str) -> str:
        arg_type = self.types.get(args[0], ctype)
        if name in _OPERATORS:
            return f"{args[0]} {_OPERATORS[name]} {args[1]}"
        if name == "rem" and arg_type not in FLOATS:  # C's % truncates, as XLA's integer rem
            return f"{args[0]} % {args[1]}"
        if name in _MATH:
            return f"{_MATH[name]}{'f' if arg_type == 'float' else ''}({', '.join(args)})"
        return _UNARY[name](self, args[0], arg_type, ctype)

    def _p_max(self, ins, params, ctype, shape):
        return self._minmax("max", ins, ctype, shape)

    def _p_min(self, ins, params, ctype, shape):
        return self._minmax("min", ins, ctype, shape)

    def _minmax(self, which, ins, ctype, shape):
        a, b = (np.broadcast_to(x, shape) for x in ins)
        out = np.empty(shape, dtype=object)
        for index in np.ndindex(shape):
            out[index] = self.value(ctype, self._minmax_scalar(which, a[index], b[index], ctype))
        return out

    def _minmax_scalar(self, which: str, a: str, b: str, ctype: str) -> str:
        if ctype in FLOATS:
            self.helpers.add(f"{which}:{ctype}")
            return f"propagating_{which}_{ctype}({a}, {b})"
        return f"({a} {'>' if which == 'max' else '<'} {b}) ? {a} : {b}"

    def _p_clamp(self, ins, params, ctype, shape):  # clamp(lo, x, hi) = min(max(x, lo), hi)
        lo, x, hi = (np.broadcast_to(v, shape) for v in ins)
        out = np.empty(shape, dtype=object)
        for index in np.ndindex(shape):
            raised = self.value(ctype, self._minmax_scalar("max", x[index], lo[index], ctype))
            out[index] = self.value(ctype, self._minmax_scalar("min", raised, hi[index], ctype))
        return out

    def _p_integer_pow(self, ins, params, ctype, shape):
        (x,) = ins
        y = int(params["y"])
        out = np.empty(shape, dtype=object)
        for index in np.ndindex(shape):
            out[index] = self._power(x[index], y, ctype)
        return out

    def _power(self, base: str, y: int, ctype: str) -> str:
        # The binary powering of JAX's integer_pow lowering, product for product.
        if y == 0:
            return self.typed(literal(1, ctype), ctype)
        reciprocal, y = y < 0, abs(y)
        acc = None
        while y > 0:
            if y & 1:
                acc = base if acc is None else self.value(ctype, f"{acc} * {base}")
            y >>= 1
            if y > 0:
                base = self.value(ctype, f"{base} * {base}")
        assert acc is not None
        return self.value(ctype, f"{literal(1, ctype)} / {acc}") if reciprocal else acc

    def _p_select_n(self, ins, params, ctype, shape):
        predicate, *cases = (np.broadcast_to(v, shape) for v in ins)
        out = np.empty(shape, dtype=object)
        for index in np.ndindex(shape):
            expr = cases[-1][index]
            for i in range(len(cases) - 2, -1, -1):  # case i where the predicate equals i
                test = f"!{predicate[index]}" if len(cases) == 2 else f"{predicate[index]} == {i}"
                expr = f"({test}) ? {cases[i][index]} : {expr}"
            out[index] = self.value(ctype, expr)
        return out

    def _p_convert_element_type(self, ins, params, ctype, shape):
        (x,) = ins
        out = np.empty(shape, dtype=object)
        for index in np.ndindex(shape):
            source = self.types.get(x[index], ctype)
            if source == ctype:
                out[index] = x[index]
            elif ctype == "int":
                out[index] = self.value(ctype, f"{x[index]} != 0")
            elif source in FLOATS and ctype in _SUFFIX:  # XLA saturates, NaN -> 0; a C cast would not
                self.helpers.add(f"convert:{source}:{ctype}")
                out[index] = self.value(ctype, f"{_converter(source, ctype)}({x[index]})")
            else:
                out[index] = self.value(ctype, f"({ctype})({x[index]})")
        return out

    def _p_round(self, ins, params, ctype, shape):
        (x,) = ins
        method = int(params.get("rounding_method", 0))  # 0: away from zero, 1: to nearest even
        function = ("round", "rint")[method] + ("f" if ctype == "float" else "")
        out = np.empty(shape, dtype=object)
        for index in np.ndindex(shape):
            out[index] = self.value(ctype, f"{function}({x[index]})")
        return out

    def _p_iota(self, ins, params, ctype, shape):
        return self._constant(
            np.broadcast_to(
                np.arange(shape[params["dimension"]]).reshape(
                    [-1 if i == params["dimension"] else 1 for i in range(len(shape))]
                ),
                shape,
            ).astype(params["dtype"])
        )

    # Structure: renaming, no code ---------------------------------------------------------------

    def _p_broadcast_in_dim(self, ins, params, ctype, shape):
        x = ins[0]
        expanded = [1] * len(shape)
        for i, d in enumerate(params["broadcast_dimensions"]):
            expanded[d] = x.shape[i]
        return np.broadcast_to(x.reshape(expanded), shape)

    def _p_reshape(self, ins, params, ctype, shape):
        return ins[0].reshape(shape)

    def _p_squeeze(self, ins, params, ctype, shape):
        return ins[0].reshape(shape)

    def _p_expand_dims(self, ins, params, ctype, shape):
        return ins[0].reshape(shape)

    def _p_slice(self, ins, params, ctype, shape):
        strides = params.get("strides") or (1,) * len(shape)
        index = tuple(
            slice(s, e, k)
            for s, e, k in zip(params["start_indices"], params["limit_indices"], strides, strict=True)
        )
        return ins[0][index]

    def _p_concatenate(self, ins, params, ctype, shape):
        return np.concatenate(ins, axis=params["dimension"])

    def _p_stack(self, ins, params, ctype, shape):
        return np.stack(ins, axis=params["axis"])

    def _p_transpose(self, ins, params, ctype, shape):
        return np.transpose(ins[0], params["permutation"])

    def _p_rev(self, ins, params, ctype, shape):
        return np.flip(ins[0], axis=tuple(params["dimensions"]))

    def _p_dynamic_slice(self, ins, params, ctype, shape):
        x, *starts = ins
        index = []
        for axis, (start, size) in enumerate(zip(starts, params["slice_sizes"], strict=True)):
            try:
                first = int(str(start.item()).rstrip("L").strip("()"))
            except ValueError:
                raise UnsupportedOperation(
                    "cannot export an index computed at run time (dynamic_slice)"
                ) from None
            first = min(max(first, 0), x.shape[axis] - size)  # XLA clamps the start into the array
            index.append(slice(first, first + size))
        return x[tuple(index)]

    # Reductions --------------------------------------------------------------------------------

    def _reduce(self, ins, params, ctype, shape, combine):
        x = ins[0]
        axes = tuple(params["axes"])
        kept = [a for a in range(x.ndim) if a not in axes]
        moved = np.transpose(x, kept + list(axes)).reshape((*shape, -1))
        out = np.empty(shape, dtype=object)
        for index in np.ndindex(shape):
            acc = moved[index][0]
            for term in moved[index][1:]:
                acc = combine(acc, term)
            out[index] = acc
        return out

    def _p_reduce_sum(self, ins, params, ctype, shape):
        return self._reduce(ins, params, ctype, shape, lambda a, b: self.value(ctype, f"{a} + {b}"))

    def _p_reduce_prod(self, ins, params, ctype, shape):
        return self._reduce(ins, params, ctype, shape, lambda a, b: self.value(ctype, f"{a} * {b}"))

    def _p_reduce_max(self, ins, params, ctype, shape):
        return self._reduce(
            ins, params, ctype, shape, lambda a, b: self.value(ctype, self._minmax_scalar("max", a, b, ctype))
        )

    def _p_reduce_min(self, ins, params, ctype, shape):
        return self._reduce(
            ins, params, ctype, shape, lambda a, b: self.value(ctype, self._minmax_scalar("min", a, b, ctype))
        )

    def _p_dot_general(self, ins, params, ctype, shape):
        lhs, rhs = ins
        (lc, rc), (lb, rb) = params["dimension_numbers"]
        lf = [a for a in range(lhs.ndim) if a not in (*lc, *lb)]
        rf = [a for a in range(rhs.ndim) if a not in (*rc, *rb)]
        lhs_m = np.transpose(lhs, [*lb, *lf, *lc])
        rhs_m = np.transpose(rhs, [*rb, *rf, *rc])
        nb, nl = len(lb), len(lf)
        out = np.empty(shape, dtype=object)
        for index in np.ndindex(shape):
            batch, left, right = index[:nb], index[nb : nb + nl], index[nb + nl :]
            a = lhs_m[batch + left].reshape(-1)
            b = rhs_m[batch + right].reshape(-1)
            acc = self.value(ctype, f"{a[0]} * {b[0]}")
            for x, y in zip(a[1:], b[1:], strict=True):
                acc = self.value(ctype, f"{acc} + {self.value(ctype, f'{x} * {y}')}")
            out[index] = acc
        return out

    def _cond(self, ins, params, out_types):
        index, *operands = ins
        branches = [self.run(branch, operands) for branch in params["branches"]]
        outs = []
        for k, ctype in enumerate(out_types):
            shape = branches[0][k].shape
            out = np.empty(shape, dtype=object)
            for element in np.ndindex(shape):
                expr = branches[-1][k][element]
                for i in range(len(branches) - 2, -1, -1):
                    expr = f"({index.item()} == {i}) ? {branches[i][k][element]} : {expr}"
                out[element] = self.value(ctype, expr)
            outs.append(out)
        return outs

    # Output ---------------------------------------------------------------------------------------

    def statements(self, outputs: list[str], indent: str = "    ") -> list[str]:
        """The declarations that ``outputs`` (C expressions) need, in order; the rest dropped."""
        live = set()
        for expr in outputs:
            live.update(_NAME.findall(expr))
        kept = []
        for line in reversed(self.lines):
            if line.name in live:
                kept.append(line)
                live.update(_NAME.findall(line.expr))
        return [f"{indent}const {line.ctype} {line.name} = {line.expr};" for line in reversed(kept)]

    def helper_definitions(self, statements: list[str] | None = None) -> list[str]:
        """The static helpers that ``statements`` call (default: every helper used): max and min
        as XLA's (NaN propagates; +0 is above -0), and XLA's saturating float-to-integer
        conversion."""
        text = None if statements is None else "\n".join(statements)
        out = []
        for item in sorted(self.helpers):
            kind, *types = item.split(":")
            if kind == "convert":
                source, target = types
                name = _converter(source, target)
                if text is not None and name not in text:
                    continue
                low, high = _BOUNDS[target]
                suffix = _SUFFIX[target]
                float_suffix = "f" if source == "float" else ""
                out.append(
                    f"static {target} {name}({source} x) {{ return (x != x) ? 0{suffix} : "
                    f"(x >= {float(high):.1f}{float_suffix}) ? {literal(high - 1, target)} : "
                    f"(x < {float(low):.1f}{float_suffix}) ? {literal(low, target)} : ({target})x; }}"
                )
                continue
            (ctype,) = types
            name = f"propagating_{kind}_{ctype}"
            if text is not None and name not in text:
                continue
            op, zero = (">", "(signbit(a) ? b : a)") if kind == "max" else ("<", "(signbit(a) ? a : b)")
            reverse = "<" if kind == "max" else ">"
            out.append(
                f"static {ctype} {name}({ctype} a, {ctype} b) "
                f"{{ return (a != a || a {op} b) ? a : (b != b || a {reverse} b) ? b : {zero}; }}"
            )
        return out


def _converter(source: str, target: str) -> str:
    return f"saturate_{source}_to_{target.replace(' ', '_')}"


def _negate(emitter, x, arg_type, ctype):
    return f"-{x}"


def _absolute(emitter, x, arg_type, ctype):
    if arg_type == "double":
        return f"fabs({x})"
    if arg_type == "float":
        return f"fabsf({x})"
    return f"({x} < 0) ? -{x} : {x}"


def _sign(emitter, x, arg_type, ctype):  # sign(+-0) = +-0 and sign(NaN) = NaN, as XLA's
    one = literal(1, ctype)
    return f"({x} > 0) ? {one} : (({x} < 0) ? -{one} : {x})"


def _logical_not(emitter, x, arg_type, ctype):
    return f"!{x}" if arg_type == "int" else f"~{x}"


def _is_finite(emitter, x, arg_type, ctype):
    return f"isfinite({x}) != 0"


def _square(emitter, x, arg_type, ctype):
    return f"{x} * {x}"


def _rsqrt(emitter, x, arg_type, ctype):
    return f"{literal(1, ctype)} / sqrt{'f' if ctype == 'float' else ''}({x})"


def _logistic(emitter, x, arg_type, ctype):
    one = literal(1, ctype)
    return f"{one} / ({one} + exp{'f' if ctype == 'float' else ''}(-{x}))"


_UNARY = {
    "neg": _negate,
    "abs": _absolute,
    "sign": _sign,
    "not": _logical_not,
    "is_finite": _is_finite,
    "square": _square,
    "rsqrt": _rsqrt,
    "logistic": _logistic,
}
