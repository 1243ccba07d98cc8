"""numba intrinsics that turn the int64 slots of a ``machine_code`` wrapper into the arguments of
the entry it wraps: arrays that view the caller's memory (no NRT meminfo: the caller holds them),
records and C function pointers. Imported only where an object file is built (numba is there)."""

from __future__ import annotations

from numba.core import cgutils, types
from numba.extending import intrinsic
from numba.np.arrayobj import populate_array


def array(array_type: types.Array):
    """``make(address, shape, strides)``: an array of exactly ``array_type`` over that memory."""

    @intrinsic
    def make(typingctx, address, shape, strides):
        def codegen(context, builder, signature, args):
            view = context.make_array(array_type)(context, builder)
            itemsize = context.get_abi_sizeof(context.get_data_type(array_type.dtype))
            populate_array(view, data=builder.inttoptr(args[0], view.data.type),
                           shape=cgutils.unpack_tuple(builder, args[1]), strides=cgutils.unpack_tuple(builder, args[2]),
                           itemsize=context.get_constant(types.intp, itemsize), meminfo=None)
            return view._getvalue()

        return array_type(address, shape, strides), codegen

    return make


def pointer(value_type):
    """``make(address)``: a record (numba passes records by address) or a C function pointer."""

    @intrinsic
    def make(typingctx, address):
        def codegen(context, builder, signature, args):
            return builder.inttoptr(args[0], context.get_value_type(value_type))

        return value_type(address), codegen

    return make
