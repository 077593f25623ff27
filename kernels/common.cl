/* common.cl - prepended to every program: fp64 and shared typedefs. */
#pragma OPENCL EXTENSION cl_khr_fp64 : enable
typedef double real;
typedef double8 real8;
typedef ulong idx_t; /* every index is 64-bit: tensors larger than 2^32 elements are allowed */
