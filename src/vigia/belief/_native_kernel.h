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
#define run_start K(run_start)
#define is_xor K(is_xor)
#define has_run K(has_run)
#define xor_run K(xor_run)
#define xor_run_blocks K(xor_run_blocks)
#define xor_step K(xor_step)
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

/* The block of a xor pass of k at inner: max(8, k inner) doubles (0 for k 0: no pass). */
#define BLOCK(k, inner) ((k) == 0 ? 0 : (k) * (inner) > LANES ? (k) * (inner) : LANES)

/* A xor pass (inner 1, 2 or 4 and k 2, 4 or 8) on the F doubles x holds (F a multiple of its
   block), into y: in each block, y[s] = sum_t C_t[s] x[s ^ t inner], C (k x block) from the
   table; the source of a register is the register xor (t inner) / WIDTH of the block, its lanes
   permuted by (t inner) % WIDTH. */
INLINE void xor_step(vec *restrict y, const vec *restrict x, const int F,
                     const double *restrict C, const int k, const int inner)
{
    const int block = BLOCK(k, inner), registers = block / WIDTH;
    /* A pass of few coefficients (2 x 2 ones: 4 AVX2 registers) names them apart, so that they
       stay in registers from block to block; the others are read from the table by the
       multiply-adds. The loops are unrolled (their bounds are constants once inlined): GCC left
       some rolled, with the registers of the block in memory. */
    vec c[8][32 / WIDTH];
    const int held = k * registers <= 4;
#pragma GCC unroll 8
    for (int t = 0; t < k; t++)
#pragma GCC unroll 8
        for (int r = 0; r < registers; r++)
            c[t][r] = held ? load(C + (size_t)(t * block + r * WIDTH)) : splat(0.0);
#pragma GCC unroll 8
    for (int b = 0; b < F / WIDTH; b += registers)
#pragma GCC unroll 8
        for (int r = 0; r < registers; r++) {
            vec acc = (held ? c[0][r] : load(C + (size_t)(r * WIDTH))) * x[b + r];
#pragma GCC unroll 8
            for (int t = 1; t < k; t++) {
                const int shift = t * inner;
                acc += (held ? c[t][r] : load(C + (size_t)(t * block + r * WIDTH)))
                       * permute(x[b + (r ^ (shift / WIDTH))], shift % WIDTH);
            }
            y[b + r] = acc;
        }
}

/* The last two or three passes of an action where they are xor passes (a run: see XOR_RUNS;
   shapes (k_i, inner_i), constants once inlined, the rows of their tables at rows), in one loop
   over the belief: block by block of F doubles (the largest block of the run: 8, 16 or 32) held
   in registers, each pass of the run applied to it in turn, then the block multiplied by the
   observation's column and stored, where a loop a pass read and wrote the whole belief each
   time; scale multiplies the coefficients of the pass of the run with the fewest, copied once.
   On the robot model (FP's last three passes are a run, GO's two) a batch took 1.09 to 1.21x as
   long pass by pass in the minutes the machine ran slow, 0.98 to 1.05x in its fast ones. */
INLINE void xor_run_blocks(double *restrict dst, const double *restrict src,
                           const uint64_t *rows, const int n, const int k0, const int inner0,
                           const int k1, const int inner1, const int k2, const int inner2,
                           const double *restrict floats, size_t S,
                           const double *restrict column, double scale)
{
    const int k[3] = {k0, k1, k2}, inner[3] = {inner0, inner1, inner2};
    const int F01 = BLOCK(k0, inner0) > BLOCK(k1, inner1) ? BLOCK(k0, inner0) : BLOCK(k1, inner1);
    const int F = F01 > BLOCK(k2, inner2) ? F01 : BLOCK(k2, inner2);
    int fewest = 0, size = 8 * 32;
    for (int i = 0; i < n; i++)
        if (k[i] * BLOCK(k[i], inner[i]) < size) {
            size = k[i] * BLOCK(k[i], inner[i]);
            fewest = i;
        }
    double scaled[8 * 32] __attribute__((aligned(64)));
    const double *C[3];
    for (int i = 0; i < n; i++)
        C[i] = floats + rows[FIELDS * i + 2];
    if (scale != 1.0) {
        for (int i = 0; i < size; i += WIDTH)
            store(scaled + i, load(C[fewest] + i) * splat(scale));
        C[fewest] = scaled;
    }
    for (size_t b = 0; b < S; b += (size_t)F) {
        vec x[32 / WIDTH], y[32 / WIDTH]; /* each pass from one into the other */
        for (int r = 0; r < F / WIDTH; r++)
            x[r] = load(src + b + (size_t)WIDTH * r);
        xor_step(y, x, F, C[0], k0, inner0);
        xor_step(x, y, F, C[1], k1, inner1);
        if (n > 2)
            xor_step(y, x, F, C[2], k2, inner2);
        for (int r = 0; r < F / WIDTH; r++)
            emit(dst, b + (size_t)WIDTH * r, n % 2 ? y[r] : x[r], column);
    }
}

/* Every run of two or three xor passes that the tables form, as n and the shapes (k, inner) of
   its passes, outer first (0, 0 past its end): the passes of an action are on axes that do not
   overlap, outer first, so a run's inners (1, 2 or 4) fall and each pass's k inner is at most
   the inner of the pass before it. */
#define XOR_RUNS(X)                                                                         \
    X(3, 2, 4, 2, 2, 2, 1) X(3, 4, 4, 2, 2, 2, 1) X(3, 8, 4, 2, 2, 2, 1)                      \
    X(2, 2, 4, 2, 2, 0, 0) X(2, 4, 4, 2, 2, 0, 0) X(2, 8, 4, 2, 2, 0, 0)                      \
    X(2, 2, 4, 2, 1, 0, 0) X(2, 4, 4, 2, 1, 0, 0) X(2, 8, 4, 2, 1, 0, 0)                      \
    X(2, 2, 4, 4, 1, 0, 0) X(2, 4, 4, 4, 1, 0, 0) X(2, 8, 4, 4, 1, 0, 0)                      \
    X(2, 2, 2, 2, 1, 0, 0) X(2, 4, 2, 2, 1, 0, 0) X(2, 8, 2, 2, 1, 0, 0)

/* A run's signature: its passes' keys, 8 bits each (0 past its end). */
#define RUN_KEY(n, k0, i0, k1, i1, k2, i2)                                                  \
    ((16 * (k0) + (i0)) | (16 * (k1) + (i1)) << 8 | (16 * (k2) + (i2)) << 16)

/* Whether XOR_RUNS has code for the run of xor passes whose keys are key (see RUN_KEY). */
INLINE int has_run(uint64_t key)
{
    switch (key) {
#define RUN(m, k0, i0, k1, i1, k2, i2) case RUN_KEY(m, k0, i0, k1, i1, k2, i2): return 1;
        XOR_RUNS(RUN)
#undef RUN
    default: return 0;
    }
}

/* The run of xor passes at rows whose signature is key (one of XOR_RUNS: see run_start). */
INLINE void xor_run(double *restrict dst, const double *restrict src, const uint64_t *rows,
                    uint64_t key, const double *restrict floats, size_t S,
                    const double *restrict column, double scale)
{
    switch (key) {
#define RUN(m, k0, i0, k1, i1, k2, i2)                                                      \
    case RUN_KEY(m, k0, i0, k1, i1, k2, i2):                                                \
        xor_run_blocks(dst, src, rows, m, k0, i0, k1, i1, k2, i2, floats, S, column, scale); \
        break;
        XOR_RUNS(RUN)
#undef RUN
    default: break;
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
#define XOR(k, inner) case 16 * k + inner: xor_pass(dst, src, table, S, k, inner, column, scale, ck); break;
    XOR_SHAPES(XOR)
#undef XOR
#define MIX(k) case 16 * k + LANES: mix_pass(dst, src, table, S, k, a, column, scale, ck); break;
    MIX_SIZES(MIX)
#undef MIX
    case BLOCK_SPARSE: block_sparse_pass(dst, src, ints + a, table, S, column, scale); break;
    default: break;
    }
}

/* Whether a pass's key is a xor pass's (16 k + inner, inner 1, 2 or 4). */
INLINE int is_xor(uint64_t key) { return key != BLOCK_SPARSE && key % 16 < LANES; }

/* Where the passes first..end end in a run of two or three xor passes (xor passes, on the
   innermost axes, come last), the first of them, and the run's signature into *key; else end.
   */
INLINE uint64_t run_start(const uint64_t *rows, uint64_t first, uint64_t end, uint64_t *key)
{
    for (uint64_t n = 3; n >= 2; n--) {
        if (end - first < n)
            continue;
        uint64_t k = 0;
        int all = 1;
        for (uint64_t i = 0; i < n; i++) {
            all &= is_xor(rows[FIELDS * (end - n + i)]);
            k |= rows[FIELDS * (end - n + i)] << (8 * i);
        }
        if (all && has_run(k)) {
            *key = k;
            return end - n;
        }
    }
    return end;
}

/* The check of src[0:S] in a loop of its own (verdict's answer), for an update whose first
   pass cannot watch it (a block-sparse pass, or the last pass: the normalizer must be known
   before it). */
INLINE int check(const double *restrict src, size_t S, checking *ck, double *total)
{
    for (size_t i = 0; i < S; i += 2 * WIDTH) {
        watch(ck, load(src + i), i, 0);
        watch(ck, load(src + i + WIDTH), i + WIDTH, 1);
    }
    return verdict(ck, total);
}

/* Eq. 6 for src under a, z into out with work (2 S numbers, 64-byte aligned), or -2.0 where
   src is no distribution: the observation's probability, src times its likelihoods (checked
   as the first pass reads src where a later pass or run follows, else in a loop before), then
   the action's passes, the last one (or the run of xor passes it ends with: xor_run_blocks)
   with its coefficients divided by that probability where it is normalizable (else out is the
   unnormalized product) and its output multiplied by the observation's column into
   out (where the action has none, src's). No loop of its own for the check nor for the
   normalization (one after the passes, on the sum of the product): with them the robot
   model's batches took 1.09 to 1.13x as long in the machine's fast minutes, 1.02 to 1.07x in
   its slow ones.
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
    uint64_t key = 0;
    /* The passes one by one up to last, the first of them watching the check; from last, the
       run of xor passes at the end (where there is one) or the last pass. */
    const uint64_t tail = run_start(rows, first, end, &key);
    const uint64_t last = tail < end ? tail : end > first ? end - 1 : end;
    const int watched = first < last && rows[FIELDS * first] != BLOCK_SPARSE;
    if (!watched && !check(src, S, &ck, &total))
        return -2.0;
    const double *x = src;
    double *y = work;
    for (uint64_t p = first; p < last; p++) {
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
    if (tail < end)
        xor_run(out, x, rows + FIELDS * tail, key, floats, S, column, scale);
    else if (first < end)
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
#undef run_start
#undef is_xor
#undef has_run
#undef xor_run
#undef xor_run_blocks
#undef xor_step
#undef checking
#undef watch
#undef verdict
#undef check
#undef update
#undef one_belief
#undef BLOCK
#undef XOR_RUNS
#undef RUN_KEY
#undef K
#undef CAT
#undef CAT_
