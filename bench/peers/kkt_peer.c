/* The sparse back-end's LDL^T of the quasi-definite KKT matrix K = [I, C^T; C, -eps I] (eps
   the back-end's default, 1e-8) against
   the strongest sparse direct solvers on the same matrix, at the peers' generic state of each
   scene (bench/peers/peer_util.h):
   - MUMPS 5 (sequential), symmetric LDL^T (SYM = 2) with numerical pivoting off (CNTL(1) = 0:
     a quasi-definite matrix has an LDL^T in every symmetric order), no scaling, in three orders:
     elastori's nested dissection (given), AMD and METIS;
   - CHOLMOD, simplicial LDL^T (its supernodal factorization is LL^T only, which K's negative
     pivots rule out), in the same three orders.
   Each factorization is timed after its symbolic analysis (median of FACTOR_RUNS), each solve
   with one right-hand side (median of SOLVE_RUNS); fill is the entries of L with its diagonal
   (MUMPS: INFOG(29), the factor's entries); the residual |K x - b| / |b| shows that every solver
   solved the same system. Run by `make bench-kkt` with OPENBLAS_NUM_THREADS=1.
   A second table gives each side two threads: elastori two workers through the desc's task
   callbacks (examples/thread_pool.h), MUMPS two OpenBLAS threads (openblas_set_num_threads;
   Debian's sequential MUMPS is built without OpenMP, so its dense frontal BLAS is where a
   second thread can work), both beside their one-thread figures from the same run. */
#define _POSIX_C_SOURCE 200809L /* clock_gettime */
#define ELASTORI_IMPLEMENTATION
#include "../../elastori.h"
#include "peer_util.h"
#include <stdlib.h>
#include <string.h>
#include <dmumps_c.h>
#include <cholmod.h>
#include "../../examples/thread_pool.h"

void openblas_set_num_threads(int threads); /* OpenBLAS's own call (MUMPS's BLAS) */

#ifndef FOLD_DIR
#define FOLD_DIR "../shared/fold"
#endif
#define FACTOR_RUNS 9
#define SOLVE_RUNS 21

/* K's lower triangle in elastori's (nested-dissection) order, by columns: 0-based. */
typedef struct kkt {
    int N;
    long nnz;
    int *col_start, *row;
    double *val;
} kkt;

static void kkt_of_model(elastori_model *m, kkt *k) {
    int j;
    long p;
    elastori__sparse_values(m, ELASTORI__KKT_EPS);
    k->N = m->sp.N;
    k->nnz = m->sp.Kp[k->N];
    k->col_start = (int *)malloc(sizeof(int) * ((size_t)k->N + 1));
    k->row = (int *)malloc(sizeof(int) * (size_t)k->nnz);
    k->val = (double *)malloc(sizeof(double) * (size_t)k->nnz);
    for (j = 0; j <= k->N; ++j) k->col_start[j] = m->sp.Kp[j];
    for (p = 0; p < k->nnz; ++p) { k->row[p] = m->sp.Ki[p]; k->val[p] = (double)m->sp.Kx[p]; }
}

static void kkt_free(kkt *k) { free(k->col_start); free(k->row); free(k->val); }

/* |K x - b| / |b| with K from its lower triangle */
static double kkt_residual(const kkt *k, const double *x, const double *b) {
    double *r = (double *)malloc(sizeof(double) * (size_t)k->N), out;
    int j, i;
    long p;
    for (i = 0; i < k->N; ++i) r[i] = -b[i];
    for (j = 0; j < k->N; ++j)
        for (p = k->col_start[j]; p < k->col_start[j + 1]; ++p) {
            i = k->row[p];
            r[i] += k->val[p] * x[j];
            if (i != j) r[j] += k->val[p] * x[i];
        }
    out = nrm(r, k->N) / nrm(b, k->N);
    free(r);
    return out;
}

static double median(double *t, int n) {
    qsort(t, (size_t)n, sizeof(double), cmp);
    return t[n / 2];
}

typedef struct result {
    double factor_ms, solve_ms, fill, residual;
    int ok;
} result;

static void print_row(const char *scene, int N, const char *solver, const char *order, const result *r, const result *ref) {
    if (!r->ok) { printf("| %s | %d | %s | %s | (failed) | | | | |\n", scene, N, solver, order); return; }
    printf("| %s | %d | %s | %s | %.3g M | %.3g | %.3g | %.1e |", scene, N, solver, order, r->fill / 1e6, r->factor_ms, r->solve_ms,
           r->residual);
    if (ref && ref != r) printf(" %.2f / %.2f |\n", r->factor_ms / ref->factor_ms, r->solve_ms / ref->solve_ms);
    else printf(" (reference) |\n");
}

static void run_elastori(elastori_model *m, const kkt *k, const double *b, result *out) {
    double tf[FACTOR_RUNS], ts[SOLVE_RUNS], t0;
    elastori__r *bb = (elastori__r *)malloc(sizeof(elastori__r) * (size_t)k->N);
    elastori__r *x = (elastori__r *)malloc(sizeof(elastori__r) * (size_t)k->N);
    double *xd = (double *)malloc(sizeof(double) * (size_t)k->N);
    int i;
    out->ok = 1;
    for (i = 0; i < k->N; ++i) bb[m->sp.perm[i]] = (elastori__r)b[i]; /* the solve takes and gives the unknowns' order */
    for (i = 0; i < FACTOR_RUNS; ++i) {
        elastori__sparse_values(m, ELASTORI__KKT_EPS);
        t0 = now();
        out->ok &= elastori__ldl_factor(m);
        tf[i] = (now() - t0) * 1e3;
    }
    for (i = 0; i < SOLVE_RUNS; ++i) {
        t0 = now();
        elastori__ldl_solve(m, bb, x);
        ts[i] = (now() - t0) * 1e3;
    }
    for (i = 0; i < k->N; ++i) xd[i] = (double)x[m->sp.perm[i]];
    out->factor_ms = median(tf, FACTOR_RUNS);
    out->solve_ms = median(ts, SOLVE_RUNS);
    out->fill = (double)m->sp.nnzL + k->N;
    out->residual = kkt_residual(k, xd, b);
    free(bb); free(x); free(xd);
}

/* order: 1 given (elastori's, the identity here), 0 AMD, 5 METIS (ICNTL(7)) */
static void run_mumps(const kkt *k, const double *b, int order, result *out) {
    DMUMPS_STRUC_C id;
    double tf[FACTOR_RUNS], ts[SOLVE_RUNS], t0;
    double *x = (double *)malloc(sizeof(double) * (size_t)k->N);
    int *perm = (int *)malloc(sizeof(int) * (size_t)k->N), j, i;
    long p;
    memset(&id, 0, sizeof id);
    memset(out, 0, sizeof *out);
    id.job = -1; id.par = 1; id.sym = 2; id.comm_fortran = -987654; /* USE_COMM_WORLD of the sequential library */
    dmumps_c(&id);
    id.icntl[0] = -1; id.icntl[1] = -1; id.icntl[2] = -1; id.icntl[3] = 0; /* silent */
    id.icntl[6] = order;  /* ICNTL(7): the ordering */
    id.icntl[7] = 0;      /* ICNTL(8): no scaling (elastori scales nothing either) */
    id.icntl[11] = 1;     /* ICNTL(12): the usual ordering, no compression by matching */
    id.cntl[0] = 0;       /* CNTL(1): no numerical pivoting */
    id.n = k->N;
    id.nnz = k->nnz;
    id.irn = (int *)malloc(sizeof(int) * (size_t)k->nnz);
    id.jcn = (int *)malloc(sizeof(int) * (size_t)k->nnz);
    id.a = (double *)malloc(sizeof(double) * (size_t)k->nnz);
    for (j = 0; j < k->N; ++j)
        for (p = k->col_start[j]; p < k->col_start[j + 1]; ++p) { id.irn[p] = k->row[p] + 1; id.jcn[p] = j + 1; id.a[p] = k->val[p]; }
    for (i = 0; i < k->N; ++i) perm[i] = i + 1;
    if (order == 1) id.perm_in = perm;
    id.job = 1;
    dmumps_c(&id);
    out->ok = id.infog[0] >= 0;
    for (i = 0; out->ok && i < FACTOR_RUNS; ++i) {
        id.job = 2;
        t0 = now();
        dmumps_c(&id);
        tf[i] = (now() - t0) * 1e3;
        out->ok = id.infog[0] >= 0;
    }
    for (i = 0; out->ok && i < SOLVE_RUNS; ++i) {
        memcpy(x, b, sizeof(double) * (size_t)k->N);
        id.rhs = x; id.nrhs = 1; id.lrhs = k->N;
        id.job = 3;
        t0 = now();
        dmumps_c(&id);
        ts[i] = (now() - t0) * 1e3;
        out->ok = id.infog[0] >= 0;
    }
    if (out->ok) {
        out->factor_ms = median(tf, FACTOR_RUNS);
        out->solve_ms = median(ts, SOLVE_RUNS);
        out->fill = id.infog[28] >= 0 ? (double)id.infog[28] : -1e6 * id.infog[28]; /* INFOG(29); negative: millions */
        out->residual = kkt_residual(k, x, b);
    }
    id.job = -2;
    dmumps_c(&id);
    free(id.irn); free(id.jcn); free(id.a); free(x); free(perm);
}

/* order: CHOLMOD_GIVEN (elastori's, the identity here), CHOLMOD_AMD, CHOLMOD_METIS */
static void run_cholmod(const kkt *k, const double *b, int order, result *out) {
    cholmod_common c;
    cholmod_sparse *A;
    cholmod_factor *L;
    cholmod_dense *B, *X = NULL;
    double tf[FACTOR_RUNS], ts[SOLVE_RUNS], t0;
    int *perm = (int *)malloc(sizeof(int) * (size_t)k->N), i, j;
    long p;
    memset(out, 0, sizeof *out);
    cholmod_start(&c);
    c.supernodal = CHOLMOD_SIMPLICIAL;
    c.final_ll = 0;
    c.nmethods = 1;
    c.method[0].ordering = order;
    c.postorder = order != CHOLMOD_GIVEN;
    A = cholmod_allocate_sparse((size_t)k->N, (size_t)k->N, (size_t)k->nnz, 1, 1, -1, CHOLMOD_REAL, &c); /* stype -1: lower */
    for (j = 0; j <= k->N; ++j) ((int *)A->p)[j] = k->col_start[j];
    for (p = 0; p < k->nnz; ++p) { ((int *)A->i)[p] = k->row[p]; ((double *)A->x)[p] = k->val[p]; }
    B = cholmod_zeros((size_t)k->N, 1, CHOLMOD_REAL, &c);
    memcpy(B->x, b, sizeof(double) * (size_t)k->N);
    for (i = 0; i < k->N; ++i) perm[i] = i;
    L = cholmod_analyze_p(A, order == CHOLMOD_GIVEN ? perm : NULL, NULL, 0, &c);
    out->ok = L != NULL;
    for (i = 0; out->ok && i < FACTOR_RUNS; ++i) {
        t0 = now();
        out->ok = cholmod_factorize(A, L, &c) && c.status == CHOLMOD_OK;
        tf[i] = (now() - t0) * 1e3;
    }
    for (i = 0; out->ok && i < SOLVE_RUNS; ++i) {
        if (X) cholmod_free_dense(&X, &c);
        t0 = now();
        X = cholmod_solve(CHOLMOD_A, L, B, &c);
        ts[i] = (now() - t0) * 1e3;
        out->ok = X != NULL;
    }
    if (out->ok) {
        out->factor_ms = median(tf, FACTOR_RUNS);
        out->solve_ms = median(ts, SOLVE_RUNS);
        out->fill = c.lnz;
        out->residual = kkt_residual(k, (const double *)X->x, b);
    }
    if (X) cholmod_free_dense(&X, &c);
    cholmod_free_dense(&B, &c);
    if (L) cholmod_free_factor(&L, &c);
    cholmod_free_sparse(&A, &c);
    cholmod_finish(&c);
    free(perm);
}

/* The scene's sparse model at the peers' generic state, its workers from pool (NULL: one); NULL
   (said in the table) when the model is refused. */
static elastori_model *scene_model(peer_scene *sc, tp_pool *pool) {
    elastori_model *m;
    elastori_error err;
    int sup[6];
    sc->desc.solver = ELASTORI_SOLVER_SPARSE;
    sc->desc.flat_start = -1;
    sc->desc.worker_count = pool ? pool->workers : 1;
    sc->desc.enqueue_task = pool ? tp_enqueue : NULL;
    sc->desc.finish_task = pool ? tp_finish : NULL;
    sc->desc.user_task_context = pool;
    if (elastori_model_create(&sc->desc, NULL, &m, &err) != ELASTORI_OK) {
        printf("| %s | (refused: %s) |\n", sc->label, err.message);
        return NULL;
    }
    peer_generic_state(m, sup, peer_supports(sc, m, sup), 3);
    return m;
}

/* the right-hand side every solver solves with */
static double *kkt_rhs(const kkt *k) {
    double *b = (double *)malloc(sizeof(double) * (size_t)k->N);
    int i;
    for (i = 0; i < k->N; ++i) b[i] = 1 + (double)(i % 7) / 7;
    return b;
}

static void bench_scene(peer_scene *sc) {
    elastori_model *m = scene_model(sc, NULL);
    kkt k;
    result ours, r;
    double *b;
    int i;
    const char *orders[3] = {"elastori's", "AMD", "METIS"};
    const int mumps_order[3] = {1, 0, 5}, cholmod_order[3] = {CHOLMOD_GIVEN, CHOLMOD_AMD, CHOLMOD_METIS};
    if (!m) return;
    kkt_of_model(m, &k);
    if (k.N <= 0) { printf("| %s | (no KKT matrix) |\n", sc->label); elastori_model_destroy(m); return; }
    b = kkt_rhs(&k);
    run_elastori(m, &k, b, &ours);
    print_row(sc->label, k.N, "elastori", orders[0], &ours, &ours);
    for (i = 0; i < 3; ++i) { run_mumps(&k, b, mumps_order[i], &r); print_row(sc->label, k.N, "MUMPS", orders[i], &r, &ours); }
    for (i = 0; i < 3; ++i) {
        run_cholmod(&k, b, cholmod_order[i], &r);
        print_row(sc->label, k.N, "CHOLMOD simplicial", orders[i], &r, &ours);
    }
    fflush(stdout);
    free(b);
    kkt_free(&k);
    elastori_model_destroy(m);
}

/* The two-thread table: elastori with one and two workers (a model made with the pool's
   callbacks: the factor and the solves split over the elimination tree's two subtrees when the
   factor is large enough to pay for it), MUMPS in its fastest order of the one-thread table with
   one and two BLAS threads; the last column: time over elastori's with two workers. */
static void bench_scene_threads(peer_scene *sc, tp_pool *pool) {
    elastori_model *m[2];
    kkt k;
    result ours[2], r[2];
    double *b, best = 0;
    int i, w, order = 1;
    const char *orders[3] = {"elastori's", "AMD", "METIS"};
    const int mumps_order[3] = {1, 0, 5};
    if (!(m[0] = scene_model(sc, NULL))) return;
    if (!(m[1] = scene_model(sc, pool))) { elastori_model_destroy(m[0]); return; }
    kkt_of_model(m[0], &k);
    b = kkt_rhs(&k);
    for (w = 0; w < 2; ++w) run_elastori(m[w], &k, b, &ours[w]);
    openblas_set_num_threads(1);
    for (i = 0; i < 3; ++i) { /* the fastest order with one thread */
        run_mumps(&k, b, mumps_order[i], &r[0]);
        if (r[0].ok && (best == 0 || r[0].factor_ms + r[0].solve_ms < best)) { best = r[0].factor_ms + r[0].solve_ms; order = i; }
    }
    run_mumps(&k, b, mumps_order[order], &r[0]);
    openblas_set_num_threads(2);
    run_mumps(&k, b, mumps_order[order], &r[1]);
    openblas_set_num_threads(1);
    print_row(sc->label, k.N, m[1]->sp.split ? "elastori, 2 workers" : "elastori, 2 workers (not split)", orders[0], &ours[1], &ours[1]);
    print_row(sc->label, k.N, "elastori, 1 worker", orders[0], &ours[0], &ours[1]);
    print_row(sc->label, k.N, "MUMPS, 2 BLAS threads", orders[order], &r[1], &ours[1]);
    print_row(sc->label, k.N, "MUMPS, 1 BLAS thread", orders[order], &r[0], &ours[1]);
    fflush(stdout);
    free(b);
    kkt_free(&k);
    elastori_model_destroy(m[0]);
    elastori_model_destroy(m[1]);
}

int main(int argc, char **argv) {
    const int sizes[3] = {16, 32, 64};
    peer_scene sc;
    int i;
    (void)argv;
    printf("K = [I, C^T; C, -eps I] of the sparse back-end at the peers' generic state (three frames raising two supports);"
           " factor and solve medians of %d and %d runs after the symbolic analysis; fill: entries of L with its diagonal;"
           " the last column: time over elastori's (factor / solve).\n\n", FACTOR_RUNS, SOLVE_RUNS);
    printf("| scene | rows of K | solver | order | fill | factor ms | solve ms | residual | over elastori |\n");
    printf("|---|---|---|---|---|---|---|---|---|\n");
    for (i = 0; i < 3; ++i) {
        if (argc > 1 && sizes[i] > 32) continue; /* any argument: the quick run */
        if (peer_scene_generated(&sc, ELASTORI_SCENE_MIURA, sizes[i])) bench_scene(&sc);
        peer_scene_free(&sc);
    }
    if (peer_scene_fold(&sc, FOLD_DIR, "origamisim_BoxPleatPyramid")) bench_scene(&sc);
    else printf("\n%s\n", sc.why);
    peer_scene_free(&sc);
    {
        tp_pool pool;
        tp_pool_start(&pool, 2);
        printf("\nTwo threads on each side: elastori's factor and solve with two workers (desc.worker_count 2, examples/thread_pool.h),"
               " MUMPS with two OpenBLAS threads in its fastest order above (the sequential library's only threads); each beside"
               " its one-thread figure from this run; the last column: time over elastori's with two workers (factor / solve).\n\n");
        printf("| scene | rows of K | solver | order | fill | factor ms | solve ms | residual | over elastori, 2 workers |\n");
        printf("|---|---|---|---|---|---|---|---|---|\n");
        for (i = 0; i < 3; ++i) {
            if (argc > 1 && sizes[i] > 32) continue;
            if (peer_scene_generated(&sc, ELASTORI_SCENE_MIURA, sizes[i])) bench_scene_threads(&sc, &pool);
            peer_scene_free(&sc);
        }
        if (peer_scene_fold(&sc, FOLD_DIR, "origamisim_BoxPleatPyramid")) bench_scene_threads(&sc, &pool);
        peer_scene_free(&sc);
        tp_pool_stop(&pool);
    }
    return 0;
}
