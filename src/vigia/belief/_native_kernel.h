/* The kernel of _native.c for one register width: included once per instruction set, with
   WIDTH (doubles a machine register holds: 8 for AVX-512, 4 for AVX2) and ISA (the suffix of
   every name here: avx512, avx2) defined and the matching GCC target pragma in force. The
   table's unit stays LANES = 8 doubles whatever WIDTH is (vigia.belief.kernel.pack_vector);
   with WIDTH 4 each of its 8-double blocks is two registers. */

#define CAT_(name, isa) name##_##isa
#define CAT(name, isa) CAT_(name, isa)
#define K(name) CAT(name, ISA)
#define vec K(vec)
#define vecu K(vecu)
#define mask K(mask)
#define load K(load)
#define store K(store)
#define splat K(splat)
#define permute K(permute)
#define lanes_sum K(lanes_sum)
#define emit K(emit)
#define xor_pass K(xor_pass)
#define mix_pass K(mix_pass)
#define block_sparse_pass K(block_sparse_pass)
#define run_pass K(run_pass)
#define checking K(checking)
#define watch K(watch)
#define verdict K(verdict)
#define check K(check)
#define update K(update)
#define one_belief K(one_belief)

typedef double vec __attribute__((vector_size(8 * WIDTH)));
typedef double vecu __attribute__((vector_size(8 * WIDTH), aligned(8)));
typedef int64_t mask __attribute__((vector_size(8 * WIDTH)));

INLINE vec load(const double *p) { return *(const vecu *)p; }
INLINE void store(double *p, vec v) { *(vecu *)p = v; }
INLINE vec splat(double x)
{
    vec v;
    for (int w = 0; w < WIDTH; w++)
        v[w] = x;
    return v;
}

/* The lanes of x in the order w ^ xor (xor 0 .. WIDTH - 1, a constant once inlined). */
INLINE vec permute(vec x, int xor)
{
    switch (xor) {
#if WIDTH == 8
    case 1: return __builtin_shuffle(x, (mask){1, 0, 3, 2, 5, 4, 7, 6});
    case 2: return __builtin_shuffle(x, (mask){2, 3, 0, 1, 6, 7, 4, 5});
    case 3: return __builtin_shuffle(x, (mask){3, 2, 1, 0, 7, 6, 5, 4});
    case 4: return __builtin_shuffle(x, (mask){4, 5, 6, 7, 0, 1, 2, 3});
    case 5: return __builtin_shuffle(x, (mask){5, 4, 7, 6, 1, 0, 3, 2});
    case 6: return __builtin_shuffle(x, (mask){6, 7, 4, 5, 2, 3, 0, 1});
    case 7: return __builtin_shuffle(x, (mask){7, 6, 5, 4, 3, 2, 1, 0});
#else
    case 1: return __builtin_shuffle(x, (mask){1, 0, 3, 2});
    case 2: return __builtin_shuffle(x, (mask){2, 3, 0, 1});
    case 3: return __builtin_shuffle(x, (mask){3, 2, 1, 0});
#endif
    default: return x;
    }
}

INLINE double lanes_sum(vec v)
{
    for (int xor = WIDTH / 2; xor >= 1; xor /= 2)
        v = v + permute(v, xor);
    return v[0];
}

/* v into dst + at; in an update's last pass (column not NULL, a constant once inlined) first
   multiplied by the observation's column there. The product written once, where a loop of its
   own after the pass read and wrote the whole belief again (4 to 12% of a batch). */
INLINE void emit(double *restrict dst, size_t at, vec v, const double *restrict column)
{
    if (column != NULL)
        v *= load(column + at);
    store(dst + at, v);
}

/* The check of a belief, register by register as a pass reads it (see watch): two running
   sums of its entries, a mask of its negative lanes, and two of its products with the
   likelihoods w (the observation's probability from each state before the move,
   vigia.belief.kernel.pack_vector), the update's normalizer. */
typedef struct {
    vec sum[2], likelihood[2];
    mask negative;
    const double *w;
} checking;

/* x, src[at:at + WIDTH], into the check (where ck is not NULL, a constant once inlined);
   i (0 or 1) picks the running sums. */
INLINE void watch(checking *ck, vec x, size_t at, int i)
{
    if (ck == NULL)
        return;
    ck->sum[i] += x;
    ck->likelihood[i] += x * load(ck->w + at);
    ck->negative |= x < splat(0.0);
}

/* Whether the belief watched is a distribution: no entry negative, the sum within
   BELIEF_TOLERANCE of 1 (a NaN or infinite entry makes the sum NaN or infinite, which fails);
   its product with the likelihoods, the observation's probability, into *total. */
INLINE int verdict(const checking *ck, double *total)
{
    mask negative = ck->negative;
    for (int xor = WIDTH / 2; xor >= 1; xor /= 2)
        negative |= (mask)permute((vec)negative, xor);
    *total = lanes_sum(ck->likelihood[0] + ck->likelihood[1]);
    return !negative[0] && fabs(lanes_sum(ck->sum[0] + ck->sum[1]) - 1.0) <= BELIEF_TOLERANCE;
}

/* A xor pass: inner 1, 2 or 4 and k 2, 4 or 8. In a block of max(8, k inner) numbers,
   y[s] = sum_t C_t[s] x[s ^ t inner], C (k x block) from the table: the source of a register
   is the register xor (t inner) / WIDTH of the block, its lanes permuted by (t inner) % WIDTH. */
INLINE void xor_pass(double *restrict dst, const double *restrict src,
                     const double *restrict C, size_t S, const int k, const int inner,
                     const double *restrict column, double scale, checking *ck)
{
    const int block = k * inner > LANES ? k * inner : LANES, registers = block / WIDTH;
    vec c[8][32 / WIDTH];
    for (int t = 0; t < k; t++)
        for (int r = 0; r < registers; r++)
            c[t][r] = load(C + (size_t)(t * block + r * WIDTH)) * splat(scale);
    for (size_t b = 0; b < S; b += (size_t)block) {
        vec x[32 / WIDTH];
        for (int r = 0; r < registers; r++) {
            x[r] = load(src + b + (size_t)WIDTH * r);
            watch(ck, x[r], b + (size_t)WIDTH * r, r & 1);
        }
        for (int r = 0; r < registers; r++) {
            vec acc = c[0][r] * x[r];
            for (int t = 1; t < k; t++) {
                const int shift = t * inner;
                acc += c[t][r] * permute(x[r ^ (shift / WIDTH)], shift % WIDTH);
            }
            emit(dst, b + (size_t)WIDTH * r, acc, column);
        }
    }
}

/* A mix pass: inner a multiple of 8; rows of WIDTH numbers k apart by inner, combined with
   the factor f (k x k, row by row) broadcast. */
INLINE void mix_pass(double *restrict dst, const double *restrict src,
                     const double *restrict f, size_t S, const int k, size_t inner,
                     const double *restrict column, double scale, checking *ck)
{
    vec m[8][8];
    for (int l = 0; l < k; l++)
        for (int j = 0; j < k; j++)
            m[l][j] = splat(f[l * k + j] * scale);
    const size_t span = inner * (size_t)k;
    for (size_t base = 0; base < S; base += span)
        for (size_t c = 0; c < inner; c += WIDTH) {
            vec x[8];
            for (int l = 0; l < k; l++) {
                x[l] = load(src + base + c + inner * l);
                watch(ck, x[l], base + c + inner * l, l & 1);
            }
            for (int j = 0; j < k; j++) {
                vec acc = m[0][j] * x[0];
                for (int l = 1; l < k; l++)
                    acc += m[l][j] * x[l];
                emit(dst, base + c + inner * j, acc, column);
            }
        }
}

/* A block-sparse pass: per output block b of 8 numbers the sum of x[l] M[l, 8b:8b + 8] over
   its entries, starts[b]..starts[b + 1] (rows after the S / 8 + 1 starts; values 8 per
   entry). */
INLINE void block_sparse_pass(double *restrict dst, const double *restrict src,
                              const uint64_t *restrict starts, const double *restrict values,
                              size_t S, const double *restrict column, double scale)
{
    const size_t blocks = S / LANES;
    const uint64_t *rows = starts + blocks + 1;
    for (size_t b = 0; b < blocks; b++) {
        vec acc[LANES / WIDTH];
        for (int h = 0; h < LANES / WIDTH; h++)
            acc[h] = splat(0.0);
        for (uint64_t e = starts[b]; e < starts[b + 1]; e++) {
            const vec x = splat(src[rows[e]]);
            for (int h = 0; h < LANES / WIDTH; h++)
                acc[h] += x * load(values + LANES * e + WIDTH * h);
        }
        for (int h = 0; h < LANES / WIDTH; h++)
            emit(dst, LANES * b + WIDTH * h, acc[h] * splat(scale), column);
    }
}

INLINE void run_pass(double *restrict dst, const double *restrict src,
                     const uint64_t *restrict ints, const double *restrict floats,
                     const uint64_t *row, size_t S, const double *restrict column, double scale,
                     checking *ck)
{
    const uint64_t key = row[0], a = row[1];
    const double *table = floats + row[2];
    switch (key) {
#define XOR(k, inner)                                                                       \
    case 16 * k + inner: xor_pass(dst, src, table, S, k, inner, column, scale, ck); break;
    XOR_SHAPES(XOR)
#undef XOR
#define MIX(k) case 16 * k + LANES: mix_pass(dst, src, table, S, k, a, column, scale, ck); break;
    MIX_SIZES(MIX)
#undef MIX
    case BLOCK_SPARSE: block_sparse_pass(dst, src, ints + a, table, S, column, scale); break;
    default: break;
    }
}

/* The check of src[0:S] in a loop of its own (verdict's answer), for an update whose first
   pass cannot watch it (a block-sparse pass, or the last pass: the normalizer must be known
   before it). */
INLINE int check(const double *restrict src, size_t S, checking *ck, double *total)
{
    /* Register by register (S is a multiple of 8, not of 2 WIDTH on AVX-512), the two running
       sums in turn. */
    for (size_t i = 0; i < S; i += WIDTH)
        watch(ck, load(src + i), i, (int)(i / WIDTH) & 1);
    return verdict(ck, total);
}

/* Eq. 6 for src under a, z into out with work (2 S numbers, 64-byte aligned), or -2.0 where
   src is no distribution: the observation's probability, src times its likelihoods (checked
   as the first pass reads src where a later pass follows, else in a loop before), then the
   action's passes, the last one with its coefficients divided by that probability where it is
   normalizable (else out is the unnormalized product) and its output multiplied by the
   observation's column into out (where the action has none, src's). No loop of its own for
   the check nor for the normalization (one after the passes, on the sum of the product): with
   them the robot model's batches took 1.05 to 1.13x as long (benchmarks/bench_kernel_ab.py,
   three runs).
   (Writing out past the cache, with streaming stores, made batches slower: the batch's rows
   fit the last-level cache.) */
INLINE double update(const double *restrict src, uint64_t a, uint64_t z,
                     const uint64_t *restrict ints, const double *restrict floats,
                     double *restrict work, double *restrict out)
{
    const uint64_t A = ints[0], Z = ints[1], S = ints[2];
    const uint64_t first = ints[HEADER + a], end = ints[HEADER + a + 1];
    const uint64_t *rows = ints + HEADER + A + 1;
    const double *column = floats + (a * Z + z) * S;
    checking ck = {{splat(0.0), splat(0.0)}, {splat(0.0), splat(0.0)}, {0},
                   floats + (A * Z + a * Z + z) * S};
    double total = 0.0;
    const int watched = end - first >= 2 && rows[FIELDS * first] != BLOCK_SPARSE;
    if (!watched && !check(src, S, &ck, &total))
        return -2.0;
    const double *x = src;
    double *y = work;
    for (uint64_t p = first; p + 1 < end; p++) {
        if (p == first && watched) {
            run_pass(y, x, ints, floats, rows + FIELDS * p, S, NULL, 1.0, &ck);
            if (!verdict(&ck, &total))
                return -2.0;
        } else
            run_pass(y, x, ints, floats, rows + FIELDS * p, S, NULL, 1.0, NULL);
        x = y;
        y = y == work ? work + S : work;
    }
    const double scale = normalizable(total) ? 1.0 / total : 1.0;
    if (first < end)
        run_pass(out, x, ints, floats, rows + FIELDS * (end - 1), S, column, scale, NULL);
    else
        for (size_t i = 0; i < S; i += WIDTH)
            emit(out, i, load(src + i) * splat(scale), column);
    return total;
}

/* One belief with work (2 S numbers, 64-byte aligned): the status's value as a number (see
   _native.c's opening comment). */
INLINE double one_belief(const double *src, int64_t a, int64_t z, const uint64_t *ints,
                         const double *floats, double *work, double *out)
{
    const uint64_t A = ints[0], Z = ints[1];
    if (a < 0 || (uint64_t)a >= A || z < 0 || (uint64_t)z >= Z)
        return -4.0;
    return update(src, (uint64_t)a, (uint64_t)z, ints, floats, work, out);
}

KERNEL static double K(one)(const double *src, int64_t a, int64_t z, const uint64_t *ints,
                            const double *floats, double *out)
{
    double total = NAN; /* stays NaN where no work space could be had */
    WITH_WORK(ints[2], work, total = one_belief(src, a, z, ints, floats, work, out));
    return total;
}

/* Rows first..end of a batch; status as _native.c's opening comment says (1 where no work
   space could be had). */
KERNEL static void K(rows)(const double *src, const int64_t *actions,
                           const int64_t *observations, const uint64_t *ints,
                           const double *floats, double *out, int64_t *status, size_t first,
                           size_t end)
{
    const uint64_t S = ints[2];
    for (size_t i = first; i < end; i++)
        status[i] = 1;
    WITH_WORK(S, work, for (size_t i = first; i < end; i++) {
        const double total = one_belief(src + i * S, actions[i], observations[i], ints, floats,
                                        work, out + i * S);
        status[i] = total == -4.0 ? 4 : total == -2.0 ? 2 : normalizable(total) ? 0 : 1;
    });
}

#undef vec
#undef vecu
#undef mask
#undef load
#undef store
#undef splat
#undef permute
#undef lanes_sum
#undef emit
#undef xor_pass
#undef mix_pass
#undef block_sparse_pass
#undef run_pass
#undef checking
#undef watch
#undef verdict
#undef check
#undef update
#undef one_belief
#undef K
#undef CAT
#undef CAT_
