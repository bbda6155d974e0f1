"""The vector kernel's steps, written as LLVM IR on vectors of eight doubles (one AVX-512 register).

Numba's compiler packs loops into vectors of four doubles at most on this CPU (LLVM prefers 256
bits on Skylake-SP) and only where it proves the loop safe; these intrinsics state the vectors
themselves, so that every step runs on whole registers, and LLVM lowers each ``<8 x double>``
to one AVX-512 register (two AVX2 ones, or four SSE ones, on CPUs without). A belief of ``S``
states (``S`` a multiple of 8) is ``S / 8`` registers, belief-major: no transposition.

A pass applies one Kronecker factor ``f`` (``k x k``) along the axis of stride ``inner``:
``y[o, j, i] = sum_l f[l, j] x[o, l, i]``. Its shape says how:

- ``inner`` a multiple of 8 (*mix*): rows of 8 numbers ``k`` apart by ``inner``, combined with
  the factor's entries broadcast: ``k * k`` multiply-adds per ``k`` registers.
- ``inner`` 1, 2 or 4 and ``k`` 2, 4 or 8 (*xor*): in a block of ``max(8, k * inner)`` numbers,
  ``y[s] = sum_t C_t[s] x[s ^ t * inner]`` with ``C_t[s] = f[j ^ t, j]`` (``j`` the axis index of
  ``s``): a lane permutation (an in-register shuffle, or another register) and a multiply-add
  per term, ``C_t`` tabled per lane.
- anything else (*block-sparse*): a matrix ``M`` (``S x S``, e.g. a transition that does not
  factor), per output register the sum of ``x[l] * M[l, 8b:8b + 8]`` over its non-zero rows.

Sums run in a fixed order per lane (the terms as listed), so results are reproducible; they
differ from numpy's order by rounding only (tests/belief compare at rtol 1e-12).
"""

from __future__ import annotations

from functools import partial

import numpy as np
from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

#: Doubles per vector.
LANES = 8
#: States up to which :func:`vector_update` keeps its work space on the stack (16 KB).
STACK_STATES = 1024
#: Pass keys in the kernel's table: ``16 k + inner`` (xor, inner 1, 2, 4), ``16 k + 8`` (mix),
#: ``BLOCK_SPARSE``.
BLOCK_SPARSE = 1
XOR_SHAPES = tuple((k, inner) for k in (2, 4, 8) for inner in (1, 2, 4))
MIX_SIZES = tuple(range(2, LANES + 1))
#: The least observation probability the kernels (all of them) divide out, as a multiplication
#: by its reciprocal (below about 5.6e-309 the reciprocal overflows to infinity, and the
#: posterior came out infinite): a row of a smaller probability fails there (status 1) and
#: takes the careful way (:meth:`vigia.belief.exact.BeliefUpdater.update_or_predict`), plain
#: numpy dividing by it.
MIN_NORMALIZER = 2.0 ** -1000

_F64 = ir.DoubleType()
_VEC = ir.VectorType(_F64, LANES)
_I32 = ir.IntType(32)
_I64 = ir.IntType(64)


def _c(value: int) -> ir.Constant:
    return ir.Constant(_I64, value)


def _data(context, builder, array_type, value, element=_F64):
    """The data pointer of an array argument, or an address passed as an integer (pointing
    to ``element`` numbers: a table its owner keeps alive)."""
    if isinstance(array_type, types.Integer):
        return builder.inttoptr(value, element.as_pointer())
    return context.make_array(array_type)(context, builder, value).data


def _at(builder, base, index):
    return builder.bitcast(builder.gep(base, [index]), _VEC.as_pointer())


def _load(builder, base, index):
    return builder.load(_at(builder, base, index), align=8)


def _store(builder, value, base, index):
    builder.store(value, _at(builder, base, index), align=8)


def _splat(builder, x):
    v = builder.insert_element(ir.Constant(_VEC, ir.Undefined), x, ir.Constant(_I32, 0))
    return builder.shuffle_vector(v, v, ir.Constant(ir.VectorType(_I32, LANES), [0] * LANES))


def _fma(builder, a, b, c):
    """``a * b + c`` rounded once (what the CPU's FMA does)."""
    name = "llvm.fma.v8f64"
    fn = builder.module.globals.get(name) or ir.Function(
        builder.module, ir.FunctionType(_VEC, [_VEC] * 3), name)
    return builder.call(fn, [a, b, c])


def _permute(builder, x, xor):
    if xor == 0:
        return x
    mask = ir.Constant(ir.VectorType(_I32, LANES), [w ^ xor for w in range(LANES)])
    return builder.shuffle_vector(x, x, mask)


#: Coefficient vectors a xor pass keeps in registers across its blocks (more: loaded per block).
HOISTED = 16


def _xor_pass(builder, dst, d, src, s, floats, table, S, k, inner):
    registers = max(1, k * inner // LANES)

    def coefficient(t, r):
        return _load(builder, floats, builder.add(table, _c((t * registers + r) * LANES)))

    # The same coefficients serve every block: loaded once (LLVM cannot hoist them out of the
    # loop itself, not knowing that the stores into dst leave the table alone).
    hoisted = ({(t, r): coefficient(t, r) for t in range(k) for r in range(registers)}
               if k * registers <= HOISTED else None)
    with cgutils.for_range(builder, builder.udiv(S, _c(LANES * registers))) as loop:
        offset = builder.mul(loop.index, _c(LANES * registers))
        at, to = builder.add(s, offset), builder.add(d, offset)
        x = [_load(builder, src, builder.add(at, _c(LANES * r))) for r in range(registers)]
        y = []
        for r in range(registers):
            acc = None
            for t in range(k):
                shift = t * inner
                term = _permute(builder, x[r ^ shift // LANES], shift % LANES)
                c = coefficient(t, r) if hoisted is None else hoisted[t, r]
                acc = builder.fmul(c, term) if acc is None else _fma(builder, c, term, acc)
            y.append(acc)
        for r in range(registers):
            _store(builder, y[r], dst, builder.add(to, _c(LANES * r)))


def _mix_pass(builder, dst, d, src, s, floats, table, S, k, inner):
    f = [[_splat(builder, builder.load(builder.gep(floats, [builder.add(table, _c(l * k + j))])))
          for j in range(k)] for l in range(k)]
    span = builder.mul(inner, _c(k))
    with cgutils.for_range(builder, builder.udiv(S, span)) as outer:
        base = builder.mul(outer.index, span)
        with cgutils.for_range(builder, builder.udiv(inner, _c(LANES))) as chunk:
            offset = builder.add(base, builder.mul(chunk.index, _c(LANES)))
            at, to = builder.add(s, offset), builder.add(d, offset)
            x = [_load(builder, src, builder.add(at, builder.mul(inner, _c(l)))) for l in range(k)]
            y = []
            for j in range(k):
                acc = builder.fmul(f[0][j], x[0])
                for l in range(1, k):
                    acc = _fma(builder, f[l][j], x[l], acc)
                y.append(acc)
            for j in range(k):
                _store(builder, y[j], dst, builder.add(to, builder.mul(inner, _c(j))))


def _block_sparse_pass(builder, dst, d, src, s, ints, starts, floats, values, S):
    acc = cgutils.alloca_once(builder, _VEC)
    with cgutils.for_range(builder, builder.udiv(S, _c(LANES))) as block:
        at = builder.add(starts, block.index)
        first = builder.load(builder.gep(ints, [at]))
        end = builder.load(builder.gep(ints, [builder.add(at, _c(1))]))
        builder.store(ir.Constant(_VEC, [0.0] * LANES), acc)
        with cgutils.for_range(builder, end, start=first) as entry:
            # The entry's row l sits after the S / 8 + 1 starts, its 8 values at values + 8 e.
            row = builder.load(builder.gep(ints, [builder.add(
                builder.add(starts, builder.add(builder.udiv(S, _c(LANES)), _c(1))),
                entry.index)]))
            x = _splat(builder, builder.load(builder.gep(src, [builder.add(s, row)])))
            m = _load(builder, floats, builder.add(values, builder.mul(entry.index, _c(LANES))))
            builder.store(_fma(builder, x, m, builder.load(acc)), acc)
        _store(builder, builder.load(acc), dst, builder.add(d, builder.mul(block.index, _c(LANES))))


def _pass(builder, dst, d, src, s, ints, floats, row, S):
    """The pass ``ints[row:row + 3]`` = ``(key, a, table)`` from ``src[s:s + S]`` into
    ``dst[d:d + S]``: xor and mix passes read ``inner`` = ``a`` and their table at
    ``floats[table:]``; a block-sparse pass its starts at ``ints[a:]`` and values at
    ``floats[table:]`` (a key without code does nothing: the table holds none)."""
    key, a, table = (builder.load(builder.gep(ints, [builder.add(row, _c(i))])) for i in range(3))
    end = builder.append_basic_block("pass.end")
    switch = builder.switch(key, end)
    cases = ([(16 * k + inner, _xor_pass, k) for k, inner in XOR_SHAPES]
             + [(16 * k + LANES, _mix_pass, k) for k in MIX_SIZES])
    for value, emit, k in cases:
        block = builder.append_basic_block(f"pass.{value}")
        switch.add_case(_c(value), block)
        with builder.goto_block(block):
            emit(builder, dst, d, src, s, floats, table, S, k,
                 value % 16 if emit is _xor_pass else a)
            builder.branch(end)
    block = builder.append_basic_block("pass.sparse")
    switch.add_case(_c(BLOCK_SPARSE), block)
    with builder.goto_block(block):
        _block_sparse_pass(builder, dst, d, src, s, ints, a, floats, table, S)
        builder.branch(end)
    builder.position_at_end(end)


def _min(builder, a, b):
    return builder.select(builder.fcmp_ordered("<", a, b), a, b)


#: Running vectors per fold in :func:`_reduce`: a quarter of the chain of dependent operations.
WAYS = 2


def _reduce(builder, registers, step, folds):
    """Runs ``step(offset)`` for every register (``offset`` = 8 r) and folds each of the
    vectors it returns with its ``(combine, start)`` of ``folds``: :data:`WAYS` running vectors
    per fold (register ``r`` into ``r % WAYS``; those past the last whole group into the
    first), combined at the end. Returns the folded vectors."""
    slots = [[cgutils.alloca_once_value(builder, ir.Constant(_VEC, [start] * LANES))
              for _ in range(WAYS)] for _, start in folds]
    groups = builder.udiv(registers, _c(WAYS))

    def fold(values, way):
        for (combine, _), slot, v in zip(folds, slots, values, strict=True):
            builder.store(combine(builder.load(slot[way]), v), slot[way])

    with cgutils.for_range(builder, groups) as loop:
        at = builder.mul(loop.index, _c(WAYS * LANES))
        for way in range(WAYS):
            fold(step(builder.add(at, _c(way * LANES))), way)
    with cgutils.for_range(builder, registers, start=builder.mul(groups, _c(WAYS))) as loop:
        fold(step(builder.mul(loop.index, _c(LANES))), 0)
    out = []
    for (combine, _), slot in zip(folds, slots, strict=True):
        v = [builder.load(x) for x in slot]
        while len(v) > 1:
            v = [combine(v[i], v[i + 1]) for i in range(0, len(v), 2)]
        out.append(v[0])
    return out


def _fold(builder, v, combine):
    """``combine`` over the lanes of ``v`` as a tree (three dependent steps, not seven)."""
    for xor in (4, 2, 1):
        v = combine(v, _permute(builder, v, xor))
    return builder.extract_element(v, ir.Constant(_I32, 0))


def _sum(builder, v):
    return _fold(builder, v, builder.fadd)


def _observe(builder, out, o, src, s, floats, column, S):
    """``out[o:o + S] = src[s:s + S] * floats[column:column + S]``, then divided by its sum
    where that is positive and finite; the sum (``out`` keeps the product otherwise)."""
    registers = builder.udiv(S, _c(LANES))

    def step(offset):
        v = builder.fmul(_load(builder, src, builder.add(s, offset)),
                         _load(builder, floats, builder.add(column, offset)))
        _store(builder, v, out, builder.add(o, offset))
        return (v,)

    (acc,) = _reduce(builder, registers, step, [(builder.fadd, 0.0)])
    total = _sum(builder, acc)
    finite = builder.and_(builder.fcmp_ordered(">", total, ir.Constant(_F64, MIN_NORMALIZER)),
                          builder.fcmp_ordered("<", total, ir.Constant(_F64, np.inf)))
    with builder.if_then(finite):
        scale = _splat(builder, builder.fdiv(ir.Constant(_F64, 1.0), total))
        with cgutils.for_range(builder, registers) as loop:
            at = builder.add(o, builder.mul(loop.index, _c(LANES)))
            _store(builder, builder.fmul(_load(builder, out, at), scale), out, at)
    return total


@intrinsic
def vector_update(typingctx, src, at, a, z, ints, floats, work, out, o):
    """Eq. 6 for the belief ``src[at:at + S]`` under action ``a`` and observation ``z``
    (``uint64``, in range) into ``out[o:o + S]``, with the table ``(ints, floats)`` of
    :func:`vigia.belief.kernel.pack_vector` (arrays, or their addresses) and ``work`` (``2 S +
    8`` numbers; None: on the stack, for ``S`` up to :data:`STACK_STATES`) as scratch: the
    action's passes one after the other, the observation's column, the normalization. Returns
    the observation's probability (not positive, or not finite: ``out`` holds the unnormalized
    product)."""
    sig = types.float64(src, at, a, z, ints, floats, work, out, o)
    on_stack = isinstance(work, types.NoneType)

    def codegen(context, builder, sig, args):
        src_p, floats_p, out_p = (
            _data(context, builder, sig.args[i], args[i]) for i in (0, 5, 7))
        ints_p = _data(context, builder, sig.args[4], args[4], _I64)
        if on_stack:
            work_p = cgutils.alloca_once(builder, _F64, size=_c(2 * STACK_STATES))
            work_p.align = 64
        else:  # rounded up to a cache line: the passes' loads and stores each touch one
            given = builder.ptrtoint(_data(context, builder, sig.args[6], args[6]), _I64)
            work_p = builder.inttoptr(builder.and_(builder.add(given, _c(63)), _c(-64)),
                                      _F64.as_pointer())
        at, a, z, o = args[1], args[2], args[3], args[8]
        A, Z, S = (builder.load(builder.gep(ints_p, [_c(i)])) for i in range(3))
        first = builder.load(builder.gep(ints_p, [builder.add(a, _c(3))]))
        end = builder.load(builder.gep(ints_p, [builder.add(a, _c(4))]))
        rows = builder.add(A, _c(4))  # after the header and the A + 1 offsets
        here = cgutils.alloca_once_value(builder, _c(0))
        with cgutils.for_range(builder, end, start=first) as loop:
            # The first pass reads the belief, the others the work space's other half.
            initial = builder.icmp_unsigned("==", loop.index, first)
            h = builder.load(here)
            to = builder.select(initial, _c(0), builder.sub(S, h))
            _pass(builder, work_p, to, builder.select(initial, src_p, work_p),
                  builder.select(initial, at, h), ints_p, floats_p,
                  builder.add(rows, builder.mul(loop.index, _c(3))), S)
            builder.store(to, here)
        none = builder.icmp_unsigned("==", first, end)
        column = builder.mul(builder.add(builder.mul(a, Z), z), S)
        return _observe(builder, out_p, o, builder.select(none, src_p, work_p),
                        builder.select(none, at, builder.load(here)), floats_p, column, S)

    return sig, codegen


@intrinsic
def vector_check(typingctx, src, s, S, tolerance):
    """Whether ``src[s:s + S]`` is a distribution: no entry negative, the sum within
    ``tolerance`` of 1 (NaN fails)."""
    sig = types.boolean(src, s, S, tolerance)

    def codegen(context, builder, sig, args):
        src_p = _data(context, builder, sig.args[0], args[0])
        s, S, tolerance = args[1], args[2], args[3]

        def step(offset):
            v = _load(builder, src_p, builder.add(s, offset))
            return v, v

        acc, m = _reduce(builder, builder.udiv(S, _c(LANES)), step,
                         [(builder.fadd, 0.0), (partial(_min, builder), 0.0)])
        total = _sum(builder, acc)
        least = _fold(builder, m, partial(_min, builder))
        near = builder.fcmp_ordered("<=", builder.call(
            builder.module.globals.get("llvm.fabs.f64") or ir.Function(
                builder.module, ir.FunctionType(_F64, [_F64]), "llvm.fabs.f64"),
            [builder.fsub(total, ir.Constant(_F64, 1.0))]), tolerance)
        return builder.and_(near, builder.fcmp_ordered(">=", least, ir.Constant(_F64, 0.0)))

    return sig, codegen


@intrinsic
def peek(typingctx, address, index):
    """``ints[index]`` of the table of ``uint64`` at ``address`` (its owner keeps it alive)."""
    sig = types.uint64(address, index)

    def codegen(context, builder, sig, args):
        at = builder.inttoptr(args[0], _I64.as_pointer())
        return builder.load(builder.gep(at, [args[1]]))

    return sig, codegen
