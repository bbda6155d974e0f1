/* The vector kernel of vigia's exact belief update (eq. 6), in C, for CPUs with AVX-512.

   It runs the table of vigia.belief.kernel.pack_vector, as the numba vector kernel
   (vigia.belief._vector) does on every CPU: per action its passes (Kronecker factors of the
   transition, or a block-sparse matrix), then the observation's column and the normalization,
   one belief at a time on vectors of eight doubles (GCC's vector extension, one AVX-512
   register each). The table's layout and the passes' shapes are documented there; this file
   only runs them, faster: the belief's check in four running sums, the product with the
   observation kept in the work space and written once, no numba boxing of a single update's
   arguments (posterior() checks them and allocates the result itself).

   Python entry points (vigia.belief.exact.BeliefUpdater calls them where available() is true):
     posterior(belief, a, z, ints, floats) -> ndarray or None
     update_one(belief, a, z, ints, floats, out) -> float
     update_batch(beliefs, actions, observations, ints, floats, out, status, threads) -> None
   posterior: the updated belief, or None where the update takes the caller's checked way (a
   belief that is no contiguous float64 vector of S numbers or no distribution, an index that
   is no int or out of range, an observation of probability 0). The others as the numba
   kernel's: the observation's probability (not positive, or not finite: the
   update failed and out holds the unnormalized product), -2.0 (status 2) for a belief that is
   no distribution (or, for update_one, no contiguous float64 vector of S numbers) and -4.0
   (status 4) for an action or observation out of range. Tables and outputs of the wrong type,
   shape or layout raise TypeError or ValueError naming the argument. */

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

#define LANES 8
/* States up to which the work space lives on the stack (16 KB). */
#define STACK_STATES 1024
/* How far a belief's sum may be from 1 (vigia.belief.kernel.BELIEF_TOLERANCE). */
#define BELIEF_TOLERANCE 1e-6
/* Rows of a batch a thread takes at a time. */
#define CHUNK 64
#define BLOCK_SPARSE 1
/* The pass shapes with code (vigia.belief._vector.XOR_SHAPES and MIX_SIZES; keys() lists them
   for the test that holds them equal): xor passes (k, inner), mix passes k. */
#define XOR_SHAPES(X) X(2, 1) X(2, 2) X(2, 4) X(4, 1) X(4, 2) X(4, 4) X(8, 1) X(8, 2) X(8, 4)
#define MIX_SIZES(X) X(2) X(3) X(4) X(5) X(6) X(7) X(8)
#define HEADER 3
#define FIELDS 3

typedef double v8 __attribute__((vector_size(64)));
typedef double v8u __attribute__((vector_size(64), aligned(8)));
typedef int64_t m8 __attribute__((vector_size(64)));

#define INLINE static inline __attribute__((always_inline))
#define KERNEL __attribute__((noinline))

/* The kernel is compiled for AVX-512 (the Python side below for the baseline CPU, which
   calls it only where the CPU has AVX-512: see available()). */
#pragma GCC push_options
#pragma GCC target("avx512f,fma")

INLINE v8 load(const double *p) { return *(const v8u *)p; }
INLINE void store(double *p, v8 v) { *(v8u *)p = v; }
INLINE v8 splat(double x) { return (v8){x, x, x, x, x, x, x, x}; }

/* The lanes of x in the order w ^ xor (xor 0..7, a constant once inlined). */
INLINE v8 permute(v8 x, int xor)
{
    switch (xor) {
    case 1: return __builtin_shuffle(x, (m8){1, 0, 3, 2, 5, 4, 7, 6});
    case 2: return __builtin_shuffle(x, (m8){2, 3, 0, 1, 6, 7, 4, 5});
    case 3: return __builtin_shuffle(x, (m8){3, 2, 1, 0, 7, 6, 5, 4});
    case 4: return __builtin_shuffle(x, (m8){4, 5, 6, 7, 0, 1, 2, 3});
    case 5: return __builtin_shuffle(x, (m8){5, 4, 7, 6, 1, 0, 3, 2});
    case 6: return __builtin_shuffle(x, (m8){6, 7, 4, 5, 2, 3, 0, 1});
    case 7: return __builtin_shuffle(x, (m8){7, 6, 5, 4, 3, 2, 1, 0});
    default: return x;
    }
}

INLINE double lanes_sum(v8 v)
{
    v = v + permute(v, 4);
    v = v + permute(v, 2);
    v = v + permute(v, 1);
    return v[0];
}

/* A xor pass: inner 1, 2 or 4 and k 2, 4 or 8. In a block of max(8, k inner) numbers,
   y[s] = sum_t C_t[s] x[s ^ t inner], C (k x registers x 8) from the table. */
INLINE void xor_pass(double *restrict dst, const double *restrict src,
                     const double *restrict C, size_t S, const int k, const int inner)
{
    const int registers = k * inner / LANES > 1 ? k * inner / LANES : 1;
    v8 c[8][4];
    for (int t = 0; t < k; t++)
        for (int r = 0; r < registers; r++)
            c[t][r] = load(C + (size_t)(t * registers + r) * LANES);
    for (size_t b = 0; b < S; b += (size_t)LANES * registers) {
        v8 x[4], y[4];
        for (int r = 0; r < registers; r++)
            x[r] = load(src + b + (size_t)LANES * r);
        for (int r = 0; r < registers; r++) {
            v8 acc = c[0][r] * x[r];
            for (int t = 1; t < k; t++) {
                const int shift = t * inner;
                acc += c[t][r] * permute(x[r ^ (shift / LANES)], shift % LANES);
            }
            y[r] = acc;
        }
        for (int r = 0; r < registers; r++)
            store(dst + b + (size_t)LANES * r, y[r]);
    }
}

/* A mix pass: inner a multiple of 8; rows of 8 numbers k apart by inner, combined with the
   factor f (k x k, row by row) broadcast. */
INLINE void mix_pass(double *restrict dst, const double *restrict src,
                     const double *restrict f, size_t S, const int k, size_t inner)
{
    v8 m[8][8];
    for (int l = 0; l < k; l++)
        for (int j = 0; j < k; j++)
            m[l][j] = splat(f[l * k + j]);
    const size_t span = inner * (size_t)k;
    for (size_t base = 0; base < S; base += span)
        for (size_t c = 0; c < inner; c += LANES) {
            const double *x0 = src + base + c;
            double *y0 = dst + base + c;
            v8 x[8];
            for (int l = 0; l < k; l++)
                x[l] = load(x0 + inner * l);
            for (int j = 0; j < k; j++) {
                v8 acc = m[0][j] * x[0];
                for (int l = 1; l < k; l++)
                    acc += m[l][j] * x[l];
                store(y0 + inner * j, acc);
            }
        }
}

/* A block-sparse pass: per output register b the sum of x[l] M[l, 8b:8b + 8] over its
   entries, starts[b]..starts[b + 1] (rows after the S / 8 + 1 starts; values 8 per entry). */
INLINE void block_sparse_pass(double *restrict dst, const double *restrict src,
                              const uint64_t *restrict starts, const double *restrict values,
                              size_t S)
{
    const size_t registers = S / LANES;
    const uint64_t *rows = starts + registers + 1;
    for (size_t b = 0; b < registers; b++) {
        v8 acc = splat(0.0);
        for (uint64_t e = starts[b]; e < starts[b + 1]; e++)
            acc += splat(src[rows[e]]) * load(values + LANES * e);
        store(dst + LANES * b, acc);
    }
}

INLINE void run_pass(double *restrict dst, const double *restrict src,
                     const uint64_t *restrict ints, const double *restrict floats,
                     const uint64_t *row, size_t S)
{
    const uint64_t key = row[0], a = row[1];
    const double *table = floats + row[2];
    switch (key) {
#define XOR(k, inner) case 16 * k + inner: xor_pass(dst, src, table, S, k, inner); break;
    XOR_SHAPES(XOR)
#undef XOR
#define MIX(k) case 16 * k + LANES: mix_pass(dst, src, table, S, k, a); break;
    MIX_SIZES(MIX)
#undef MIX
    case BLOCK_SPARSE: block_sparse_pass(dst, src, ints + a, table, S); break;
    default: break;
    }
}

/* Whether src[0:S] is a distribution: no entry negative, the sum within BELIEF_TOLERANCE of
   1 (a NaN or infinite entry makes the sum NaN or infinite, which fails). Four running sums
   and a mask of the negative lanes: no chain of dependent operations longer than S / 32. */
INLINE int is_distribution(const double *restrict src, size_t S)
{
    v8 s0 = splat(0.0), s1 = splat(0.0), s2 = splat(0.0), s3 = splat(0.0);
    m8 negative = {0};
    size_t i = 0;
    for (; i + 4 * LANES <= S; i += 4 * LANES) {
        const v8 a = load(src + i), b = load(src + i + LANES), c = load(src + i + 2 * LANES),
                 d = load(src + i + 3 * LANES);
        s0 += a;
        s1 += b;
        s2 += c;
        s3 += d;
        negative |= (a < splat(0.0)) | (b < splat(0.0)) | (c < splat(0.0)) | (d < splat(0.0));
    }
    for (; i < S; i += LANES) {
        const v8 a = load(src + i);
        s0 += a;
        negative |= a < splat(0.0);
    }
    negative |= (m8)permute((v8)negative, 4);
    negative |= (m8)permute((v8)negative, 2);
    negative |= (m8)permute((v8)negative, 1);
    return !negative[0] && fabs(lanes_sum((s0 + s1) + (s2 + s3)) - 1.0) <= BELIEF_TOLERANCE;
}

/* Eq. 6 for src under a, z into out with work (2 S numbers, 64-byte aligned): the action's
   passes, then the product with the observation's column (in work), divided by its sum into
   out where that sum is positive and finite (else out is the product); the sum. (Writing
   out past the cache, with streaming stores, made batches slower: the batch's rows fit the
   last-level cache.) */
INLINE double update(const double *restrict src, uint64_t a, uint64_t z,
                     const uint64_t *restrict ints, const double *restrict floats,
                     double *restrict work, double *restrict out)
{
    const uint64_t A = ints[0], Z = ints[1], S = ints[2];
    const uint64_t first = ints[HEADER + a], end = ints[HEADER + a + 1];
    const uint64_t *rows = ints + HEADER + A + 1;
    const double *x = src;
    double *y = work;
    for (uint64_t p = first; p < end; p++) {
        run_pass(y, x, ints, floats, rows + FIELDS * p, S);
        x = y;
        y = y == work ? work + S : work;
    }
    const double *column = floats + (a * Z + z) * S;
    v8 s0 = splat(0.0), s1 = splat(0.0);
    size_t i = 0;
    for (; i + 2 * LANES <= S; i += 2 * LANES) {
        const v8 u = load(x + i) * load(column + i);
        const v8 v = load(x + i + LANES) * load(column + i + LANES);
        store(y + i, u);
        store(y + i + LANES, v);
        s0 += u;
        s1 += v;
    }
    for (; i < S; i += LANES) {
        const v8 u = load(x + i) * load(column + i);
        store(y + i, u);
        s0 += u;
    }
    const double total = lanes_sum(s0 + s1);
    const v8 scale = splat(total > 0.0 && total < INFINITY ? 1.0 / total : 1.0);
    for (i = 0; i < S; i += LANES)
        store(out + i, load(y + i) * scale);
    return total;
}

/* One belief with work (2 S numbers, 64-byte aligned): the status's value as a number (see
   the file's comment). */
INLINE double one_belief(const double *src, int64_t a, int64_t z, const uint64_t *ints,
                         const double *floats, double *work, double *out)
{
    const uint64_t A = ints[0], Z = ints[1], S = ints[2];
    if (a < 0 || (uint64_t)a >= A || z < 0 || (uint64_t)z >= Z)
        return -4.0;
    if (!is_distribution(src, S))
        return -2.0;
    return update(src, (uint64_t)a, (uint64_t)z, ints, floats, work, out);
}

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

KERNEL static double one(const double *src, int64_t a, int64_t z, const uint64_t *ints,
                         const double *floats, double *out)
{
    double total = NAN; /* stays NaN where no work space could be had */
    WITH_WORK(ints[2], work, total = one_belief(src, a, z, ints, floats, work, out));
    return total;
}

/* Rows first..end of a batch; status as the file's comment says (1 where no work space could
   be had). */
KERNEL static void rows(const double *src, const int64_t *actions, const int64_t *observations,
                        const uint64_t *ints, const double *floats, double *out,
                        int64_t *status, size_t first, size_t end)
{
    const uint64_t S = ints[2];
    for (size_t i = first; i < end; i++)
        status[i] = 1;
    WITH_WORK(S, work, for (size_t i = first; i < end; i++) {
        const double total = one_belief(src + i * S, actions[i], observations[i], ints, floats,
                                        work, out + i * S);
        status[i] = total == -4.0 ? 4 : total == -2.0 ? 2 : total > 0.0 && total < INFINITY ? 0 : 1;
    });
}

#pragma GCC pop_options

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
    if (total > 0.0 && total < INFINITY)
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
    __builtin_cpu_init();
    return PyBool_FromLong(__builtin_cpu_supports("avx512f") && __builtin_cpu_supports("fma"));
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
     "available() -> bool: whether this CPU runs the kernel (it has AVX-512F and FMA)."},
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
    PyObject *m = PyModule_Create(&module);
    if (m == NULL)
        return NULL;
    /* The table's constants, for the tests that hold them equal to the Python side's. */
    if (PyModule_AddIntConstant(m, "LANES", LANES) || PyModule_AddIntConstant(m, "HEADER", HEADER)
        || PyModule_AddIntConstant(m, "FIELDS", FIELDS)
        || PyModule_AddIntConstant(m, "BLOCK_SPARSE", BLOCK_SPARSE)
        || PyModule_AddIntConstant(m, "STACK_STATES", STACK_STATES)
        || PyModule_AddObject(m, "BELIEF_TOLERANCE", PyFloat_FromDouble(BELIEF_TOLERANCE))) {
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
