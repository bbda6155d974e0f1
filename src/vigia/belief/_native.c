/* The vector kernel of vigia's exact belief update (eq. 6), in C, for CPUs with AVX-512 or AVX2.

   It runs the table of vigia.belief.kernel.pack_vector, as the numba vector kernel
   (vigia.belief._vector) does on every CPU: per action its passes (Kronecker factors of the
   transition, or a block-sparse matrix), then the observation's column and the normalization,
   one belief at a time on machine vectors (GCC's vector extension: eight doubles, one AVX-512
   register, or four, one AVX2 register; the kernel is in _native_kernel.h, compiled once for
   each, and the module runs the widest the CPU has, ISA names it). The table's layout and the
   passes' shapes are documented there; this file only runs them, faster: the belief checked
   as the first pass reads it, with its product with the table's likelihoods (eq. 6's
   normalizer, known before the passes: the last one's coefficients divided by it and its
   output multiplied by the observation's column as it is stored, no loop after the passes),
   no numba boxing of a single update's arguments (posterior() checks them and allocates the
   result itself).

   Python entry points (vigia.belief.exact.BeliefUpdater calls them where available() is true):
     posterior(belief, a, z, ints, floats) -> ndarray or None
     update_one(belief, a, z, ints, floats, out) -> float
     update_batch(beliefs, actions, observations, ints, floats, out, status, threads) -> None
   posterior: the updated belief, or None where the update takes the caller's checked way (a
   belief that is no contiguous float64 vector of S numbers or no distribution, an index that
   is no int or out of range, an observation of probability 0 or below MIN_NORMALIZER). The
   others as the numba kernel's: the observation's probability (not above MIN_NORMALIZER, or
   not finite: the update failed, status 1, and out holds the unnormalized product), -2.0
   (status 2) for a belief that is no distribution (or, for update_one, no contiguous float64
   vector of S numbers) and -4.0 (status 4) for an action or observation out of range. Tables
   and outputs of the wrong type, shape or layout raise TypeError or ValueError naming the
   argument. */

#define PY_SSIZE_T_CLEAN
#include <Python.h>
#define NPY_NO_DEPRECATED_API NPY_1_7_API_VERSION
#include <numpy/arrayobject.h>

#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#ifdef _OPENMP
#include <omp.h>
#include <pthread.h>
#endif

/* Doubles in a block of the table (vigia.belief._vector.LANES), whatever the register width. */
#define LANES 8
/* States up to which the work space lives on the stack (16 KB). */
#define STACK_STATES 1024
/* How far a belief's sum may be from 1 (vigia.belief.kernel.BELIEF_TOLERANCE). */
#define BELIEF_TOLERANCE 1e-6
/* The least observation probability the kernel divides out (vigia.belief._vector.MIN_NORMALIZER:
   below, its reciprocal may overflow; the row fails, status 1, and the caller divides). */
#define MIN_NORMALIZER 0x1p-1000
/* Rows of a batch a thread takes at a time. */
#define CHUNK 64
#define BLOCK_SPARSE 1
/* The pass shapes with code (vigia.belief._vector.XOR_SHAPES and MIX_SIZES; keys() lists them
   for the test that holds them equal): xor passes (k, inner), mix passes k. */
#define XOR_SHAPES(X) X(2, 1) X(2, 2) X(2, 4) X(4, 1) X(4, 2) X(4, 4) X(8, 1) X(8, 2) X(8, 4)
#define MIX_SIZES(X) X(2) X(3) X(4) X(5) X(6) X(7) X(8)
#define HEADER 3
#define FIELDS 3

#define INLINE static inline __attribute__((always_inline))
#define KERNEL __attribute__((noinline))

/* Whether the kernel divides the observation's probability total out (see MIN_NORMALIZER). */
INLINE int normalizable(double total) { return total > MIN_NORMALIZER && total < INFINITY; }

/* Work space for S states: on the stack (for S up to STACK_STATES) or the heap. */
#define WITH_WORK(S, work, body)                                                            \
    do {                                                                                    \
        if ((S) <= STACK_STATES) {                                                          \
            double work[2 * STACK_STATES] __attribute__((aligned(64)));                     \
            body;                                                                           \
        } else {                                                                            \
            double *work = aligned_alloc(64, (2 * (S) * sizeof(double) + 63) / 64 * 64);    \
            if (work != NULL) {                                                             \
                body;                                                                       \
                free(work);                                                                 \
            }                                                                               \
        }                                                                                   \
    } while (0)

/* The kernel twice, for AVX-512 (8 doubles a register) and for AVX2 (4), each compiled for
   its instruction set (the Python side below for the baseline CPU): one_avx512, rows_avx512,
   one_avx2, rows_avx2. PyInit__native picks the widest the CPU runs (see available()). */
#pragma GCC push_options
#pragma GCC target("avx512f,fma")
#define WIDTH 8
#define ISA avx512
#include "_native_kernel.h"
#undef WIDTH
#undef ISA
#pragma GCC pop_options

#pragma GCC push_options
#pragma GCC target("avx2,fma")
#define WIDTH 4
#define ISA avx2
#include "_native_kernel.h"
#undef WIDTH
#undef ISA
#pragma GCC pop_options

typedef double (*one_kernel)(const double *, int64_t, int64_t, const uint64_t *,
                             const double *, double *);
typedef void (*rows_kernel)(const double *, const int64_t *, const int64_t *,
                            const uint64_t *, const double *, double *, int64_t *, size_t,
                            size_t);
/* The kernel this CPU runs, set by PyInit__native (NULL where it has neither AVX-512 nor AVX2
   with FMA: available() is then false and nothing calls them), and its name. */
static one_kernel one;
static rows_kernel rows;
static const char *isa = "";

/* -- the Python side ----------------------------------------------------------------------- */

/* arg as an aligned, C-contiguous, writable (where asked) array of type, ndim dimensions:
   its data, or NULL with TypeError naming the argument. */
static void *data_of(PyObject *arg, const char *name, int type, int ndim, int writable)
{
    if (!PyArray_Check(arg)) {
        PyErr_Format(PyExc_TypeError, "%s must be a numpy array, not %s", name,
                     Py_TYPE(arg)->tp_name);
        return NULL;
    }
    PyArrayObject *array = (PyArrayObject *)arg;
    if (PyArray_TYPE(array) != type || PyArray_NDIM(array) != ndim
        || !PyArray_IS_C_CONTIGUOUS(array) || !PyArray_ISALIGNED(array)
        || (writable && !PyArray_ISWRITEABLE(array))) {
        PyErr_Format(PyExc_TypeError,
                     "%s must be a C-contiguous%s %d-dimensional array of %s", name,
                     writable ? ", writable" : "", ndim,
                     type == NPY_FLOAT64 ? "float64" : type == NPY_INT64 ? "int64" : "uint64");
        return NULL;
    }
    return PyArray_DATA(array);
}

/* arg a C-contiguous, aligned float64 vector of S numbers (else NULL, no error set). */
static const double *belief_of(PyObject *arg, npy_intp S)
{
    if (!PyArray_Check(arg))
        return NULL;
    PyArrayObject *array = (PyArrayObject *)arg;
    if (PyArray_TYPE(array) != NPY_FLOAT64 || PyArray_NDIM(array) != 1
        || PyArray_DIM(array, 0) != S || !PyArray_IS_C_CONTIGUOUS(array)
        || !PyArray_ISALIGNED(array))
        return NULL;
    return PyArray_DATA(array);
}

static PyObject *update_one(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    (void)self;
    if (nargs != 6) {
        PyErr_SetString(PyExc_TypeError,
                        "update_one(belief, a, z, ints, floats, out) takes 6 arguments");
        return NULL;
    }
    const uint64_t *ints = data_of(args[3], "ints", NPY_UINT64, 1, 0);
    const double *floats = ints ? data_of(args[4], "floats", NPY_FLOAT64, 1, 0) : NULL;
    double *out = floats ? data_of(args[5], "out", NPY_FLOAT64, 1, 1) : NULL;
    if (out == NULL)
        return NULL;
    const npy_intp S = (npy_intp)ints[2];
    if (PyArray_DIM((PyArrayObject *)args[5], 0) != S) {
        PyErr_Format(PyExc_ValueError, "out must have %zd numbers", S);
        return NULL;
    }
    const int64_t a = PyLong_AsLongLong(args[1]), z = PyLong_AsLongLong(args[2]);
    if ((a == -1 || z == -1) && PyErr_Occurred())
        return NULL;
    /* A belief of another type, length or layout: -2, for the caller's checks to word. */
    const double *belief = belief_of(args[0], S);
    return PyFloat_FromDouble(belief == NULL ? -2.0 : one(belief, a, z, ints, floats, out));
}

static PyObject *posterior(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    (void)self;
    if (nargs != 5) {
        PyErr_SetString(PyExc_TypeError,
                        "posterior(belief, a, z, ints, floats) takes 5 arguments");
        return NULL;
    }
    const uint64_t *ints = data_of(args[3], "ints", NPY_UINT64, 1, 0);
    const double *floats = ints ? data_of(args[4], "floats", NPY_FLOAT64, 1, 0) : NULL;
    if (floats == NULL)
        return NULL;
    npy_intp S = (npy_intp)ints[2];
    const double *belief = belief_of(args[0], S);
    if (belief == NULL || !PyLong_CheckExact(args[1]) || !PyLong_CheckExact(args[2]))
        Py_RETURN_NONE;
    int overflow_a, overflow_z;
    const long long a = PyLong_AsLongLongAndOverflow(args[1], &overflow_a);
    const long long z = PyLong_AsLongLongAndOverflow(args[2], &overflow_z);
    if (overflow_a || overflow_z)
        Py_RETURN_NONE;
    PyObject *out = PyArray_SimpleNew(1, &S, NPY_FLOAT64);
    if (out == NULL)
        return NULL;
    const double total = one(belief, a, z, ints, floats, PyArray_DATA((PyArrayObject *)out));
    if (normalizable(total))
        return out;
    Py_DECREF(out);
    Py_RETURN_NONE;
}

#ifdef _OPENMP
/* GNU OpenMP's threads do not survive fork(): a child of a process that ran a parallel region
   (here, or in numba's kernels) hangs in its first one. A forked child runs its batches on its
   own thread. */
static int forked;

static void after_fork_in_child(void) { forked = 1; }
#endif

static PyObject *update_batch(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    (void)self;
    if (nargs != 8) {
        PyErr_SetString(PyExc_TypeError, "update_batch(beliefs, actions, observations, ints, "
                                         "floats, out, status, threads) takes 8 arguments");
        return NULL;
    }
    const double *beliefs = data_of(args[0], "beliefs", NPY_FLOAT64, 2, 0);
    const int64_t *actions = beliefs ? data_of(args[1], "actions", NPY_INT64, 1, 0) : NULL;
    const int64_t *observations =
        actions ? data_of(args[2], "observations", NPY_INT64, 1, 0) : NULL;
    const uint64_t *ints = observations ? data_of(args[3], "ints", NPY_UINT64, 1, 0) : NULL;
    const double *floats = ints ? data_of(args[4], "floats", NPY_FLOAT64, 1, 0) : NULL;
    double *out = floats ? data_of(args[5], "out", NPY_FLOAT64, 2, 1) : NULL;
    int64_t *status = out ? data_of(args[6], "status", NPY_INT64, 1, 1) : NULL;
    if (status == NULL)
        return NULL;
    const long threads = PyLong_AsLong(args[7]);
    if (threads == -1 && PyErr_Occurred())
        return NULL;
    const npy_intp B = PyArray_DIM((PyArrayObject *)args[0], 0);
    const npy_intp S = (npy_intp)ints[2];
    PyArrayObject *const *arrays = (PyArrayObject *const *)args;
    if (PyArray_DIM(arrays[0], 1) != S || PyArray_DIM(arrays[5], 0) != B
        || PyArray_DIM(arrays[5], 1) != S || PyArray_DIM(arrays[1], 0) != B
        || PyArray_DIM(arrays[2], 0) != B || PyArray_DIM(arrays[6], 0) != B) {
        PyErr_Format(PyExc_ValueError, "update_batch: beliefs and out must be (%zd, %zd), "
                     "actions, observations and status (%zd,)", B, S, B);
        return NULL;
    }
    Py_BEGIN_ALLOW_THREADS
#ifdef _OPENMP
    /* Chunks of CHUNK rows handed out as threads come free: a thread that wakes late (a
       sleeping core of a virtual machine can take a good part of a batch's time) takes fewer
       chunks instead of holding the batch up by its share. */
    if (threads > 1 && B > CHUNK && !forked) {
        const long chunks = (long)((B + CHUNK - 1) / CHUNK);
#pragma omp parallel for num_threads(threads) schedule(dynamic, 1)
        for (long c = 0; c < chunks; c++)
            rows(beliefs, actions, observations, ints, floats, out, status, (size_t)c * CHUNK,
                 (size_t)(c + 1) * CHUNK < (size_t)B ? (size_t)(c + 1) * CHUNK : (size_t)B);
    } else
#endif
        rows(beliefs, actions, observations, ints, floats, out, status, 0, (size_t)B);
    Py_END_ALLOW_THREADS
    Py_RETURN_NONE;
}

static PyObject *keys(PyObject *self, PyObject *unused)
{
    (void)self;
    (void)unused;
    const long known[] = {
#define XOR(k, inner) 16 * k + inner,
        XOR_SHAPES(XOR)
#undef XOR
#define MIX(k) 16 * k + LANES,
        MIX_SIZES(MIX)
#undef MIX
        BLOCK_SPARSE};
    const Py_ssize_t n = (Py_ssize_t)(sizeof known / sizeof known[0]);
    PyObject *out = PyTuple_New(n);
    for (Py_ssize_t i = 0; out != NULL && i < n; i++) {
        PyObject *key = PyLong_FromLong(known[i]);
        if (key == NULL) {
            Py_CLEAR(out);
            break;
        }
        PyTuple_SET_ITEM(out, i, key);
    }
    return out;
}

static PyObject *available(PyObject *self, PyObject *unused)
{
    (void)self;
    (void)unused;
    return PyBool_FromLong(one != NULL);
}

static PyMethodDef methods[] = {
    {"posterior", (PyCFunction)(void (*)(void))posterior, METH_FASTCALL,
     "posterior(belief, a, z, ints, floats) -> ndarray or None: eq. 6 for one belief."},
    {"update_one", (PyCFunction)(void (*)(void))update_one, METH_FASTCALL,
     "update_one(belief, a, z, ints, floats, out) -> float: eq. 6 for one belief."},
    {"update_batch", (PyCFunction)(void (*)(void))update_batch, METH_FASTCALL,
     "update_batch(beliefs, actions, observations, ints, floats, out, status, threads)."},
    {"keys", keys, METH_NOARGS, "keys() -> tuple: the pass keys this kernel has code for."},
    {"available", available, METH_NOARGS,
     "available() -> bool: whether this CPU runs the kernel (it has AVX-512F, or AVX2, with FMA)."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "_native",
    "The vector kernel of the exact belief update, in C (see vigia.belief.kernel).", -1,
    methods, NULL, NULL, NULL, NULL,
};

PyMODINIT_FUNC PyInit__native(void)
{
    import_array();
    __builtin_cpu_init();
    if (__builtin_cpu_supports("fma") && __builtin_cpu_supports("avx512f")) {
        one = one_avx512;
        rows = rows_avx512;
        isa = "avx512";
    } else if (__builtin_cpu_supports("fma") && __builtin_cpu_supports("avx2")) {
        one = one_avx2;
        rows = rows_avx2;
        isa = "avx2";
    }
    PyObject *m = PyModule_Create(&module);
    if (m == NULL)
        return NULL;
    /* The table's constants, for the tests that hold them equal to the Python side's. */
    if (PyModule_AddIntConstant(m, "LANES", LANES) || PyModule_AddIntConstant(m, "HEADER", HEADER)
        || PyModule_AddIntConstant(m, "FIELDS", FIELDS)
        || PyModule_AddIntConstant(m, "BLOCK_SPARSE", BLOCK_SPARSE)
        || PyModule_AddIntConstant(m, "STACK_STATES", STACK_STATES)
        || PyModule_AddObject(m, "BELIEF_TOLERANCE", PyFloat_FromDouble(BELIEF_TOLERANCE))
        || PyModule_AddObject(m, "MIN_NORMALIZER", PyFloat_FromDouble(MIN_NORMALIZER))
        || PyModule_AddStringConstant(m, "ISA", isa)) {
        Py_DECREF(m);
        return NULL;
    }
#ifdef _OPENMP
    if (pthread_atfork(NULL, NULL, after_fork_in_child) != 0) {
        PyErr_SetString(PyExc_ImportError, "vigia.belief._native: pthread_atfork failed");
        Py_DECREF(m);
        return NULL;
    }
#endif
    return m;
}
