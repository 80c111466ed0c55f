"""One grain's ``(x, y)`` row as one 16-byte operand in numba kernels (issue 24, part 2).

A C-contiguous ``(n, 2)`` float64 array holds grain ``i``'s ``x`` and ``y`` side by side.
numba's LLVM pipeline leaves ``out[i, 0] += a; out[i, 1] += b`` as two scalar
read-modify-writes (``vaddsd``; a ``complex128`` view of the rows compiles the same way),
so these intrinsics emit the 2-wide form directly: one ``<2 x double>`` load, one
``vaddpd`` / ``vsubpd`` on an xmm register, one store.  Each lane is the same single IEEE
addition as the scalar code, so the results are the same bits.  Measured figures are in
the notes of :mod:`isostat.packing._kernels`.

The intrinsics accept only C-contiguous 2-D float64 arrays (a typing error otherwise); the
caller guarantees the second axis has length 2 and the row index is in range (no bounds
check, like numba's default indexing).
"""

from __future__ import annotations

from llvmlite import ir
from numba import types
from numba.extending import intrinsic

_V2 = ir.VectorType(ir.DoubleType(), 2)
_LANE = (ir.Constant(ir.IntType(32), 0), ir.Constant(ir.IntType(32), 1))


def _is_rows(arr) -> bool:
    return (isinstance(arr, types.Array) and arr.ndim == 2 and arr.layout == "C"
            and arr.dtype == types.float64)


def _row_pointer(context, builder, arrty, arr, i):
    data = context.make_array(arrty)(context, builder, arr).data
    return builder.bitcast(builder.gep(data, [builder.mul(i, ir.Constant(i.type, 2))]),
                           _V2.as_pointer())


def _pair(builder, a, b):
    v = builder.insert_element(ir.Constant(_V2, ir.Undefined), a, _LANE[0])
    return builder.insert_element(v, b, _LANE[1])


def _row_update(subtract: bool):
    def typer(typingctx, out, i, a, b):
        if not (_is_rows(out) and isinstance(i, types.Integer)):
            return None
        sig = types.void(out, i, types.float64, types.float64)

        def codegen(context, builder, signature, args):
            arr, idx, va, vb = args
            va = context.cast(builder, va, signature.args[2], types.float64)
            vb = context.cast(builder, vb, signature.args[3], types.float64)
            ptr = _row_pointer(context, builder, signature.args[0], arr, idx)
            cur = builder.load(ptr, align=8)
            add = _pair(builder, va, vb)
            builder.store(builder.fsub(cur, add) if subtract else builder.fadd(cur, add),
                          ptr, align=8)
            return context.get_dummy_value()

        return sig, codegen

    return typer


#: ``row_add(out, i, a, b)``: ``out[i, 0] += a; out[i, 1] += b`` in one 2-wide add.
row_add = intrinsic(_row_update(False))
#: ``row_sub(out, i, a, b)``: ``out[i, 0] -= a; out[i, 1] -= b`` in one 2-wide subtract.
row_sub = intrinsic(_row_update(True))


@intrinsic
def row_separation(typingctx, pos, i, j, shift):
    """``(pos[j, 0] - pos[i, 0] - shift, pos[j, 1] - pos[i, 1] - 0.0)`` as two 2-wide
    subtractions; ``y - (+0.0)`` is ``y`` for every ``y`` (``-0.0`` included)."""
    if not (_is_rows(pos) and isinstance(i, types.Integer) and isinstance(j, types.Integer)):
        return None
    ret = types.UniTuple(types.float64, 2)
    sig = ret(pos, i, j, types.float64)

    def codegen(context, builder, signature, args):
        arr, vi, vj, vs = args
        vs = context.cast(builder, vs, signature.args[3], types.float64)
        rj = builder.load(_row_pointer(context, builder, signature.args[0], arr, vj), align=8)
        ri = builder.load(_row_pointer(context, builder, signature.args[0], arr, vi), align=8)
        zero = ir.Constant(ir.DoubleType(), 0.0)
        d = builder.fsub(builder.fsub(rj, ri), _pair(builder, vs, zero))
        return context.make_tuple(builder, ret, [builder.extract_element(d, _LANE[0]),
                                                 builder.extract_element(d, _LANE[1])])

    return sig, codegen
