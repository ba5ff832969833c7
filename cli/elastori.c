/* build/elastori: the command-line tool for batch and headless use.

   elastori solve SCENE [OPTIONS]   run the frames, write the final state
   elastori info  SCENE [OPTIONS]   print one JSON object: vertices, edges, hinges, unknowns,
                                    equations, rank, nullity
   With --json, stdout holds exactly one JSON document and everything for people goes to stderr.
   Exit status (see usage()): 0 converged, 1 internal error, 2 bad arguments or input, 3 stopped
   short (a fold) or the last frame not converged (a limit reached, stalled or undone), 4
   infeasible, 5 non-finite. */
#define ELASTORI_IMPLEMENTATION
#include "../elastori.h"
#include "../examples/thread_pool.h"
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <errno.h>
#include <math.h>
#include <time.h>

/* the host clock for --time-budget */
static double monotonic_seconds(void *user) {
    struct timespec t;
    (void)user;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

#define MAX_LIST 4096

/* exit statuses, as usage() lists them */
enum {
    EXIT_CONVERGED = 0,
    EXIT_INTERNAL = 1,   /* out of memory, a write that failed */
    EXIT_BAD_INPUT = 2,  /* arguments, files, meshes */
    EXIT_STOPPED = 3,    /* a fold stopped short of the asked percent, or the last frame spent a budget */
    EXIT_INFEASIBLE = 4, /* the constraints contradict each other */
    EXIT_NON_FINITE = 5
};

/* info's rank: the dense back-end's (complete orthogonal decomposition) up to this many
   vertices, the sparse one's (inertia of a shifted LDL^T) above */
#define DENSE_RANK_MAX_VERTICES 400

typedef struct drag {
    int v;
    double p[3];
} drag;

typedef struct options {
    const char *command;
    elastori_scene_params scene;
    int have_scene;
    int supports[MAX_LIST], nsupports;
    int anchors[MAX_LIST], nanchors;
    drag drags[MAX_LIST];
    int ndrags;
    int frames;
    int json;
    int rigid_panels;
    elastori_solver solver;
    int solver_set;            /* --solver given; else sparse, or dense for info's rank */
    int preconditioner;        /* < 0: none asked; else the back-end it names */
    const char *fold_path;
    int frame;
    double fold_percent;       /* < 0: no actuation */
    double fold_step;          /* largest continuation step in percent (0: the library's 5) */
    double crease_k, panel_k;  /* < 0: defaults */
    const char *out, *obj;
    int threads;               /* --threads: workers of the sparse back-end (1: the calling thread only) */
    elastori_settings settings;
} options;

static void usage(FILE *f) {
    fputs("usage: elastori solve SCENE [OPTIONS]   run the frames, write the final state\n"
          "       elastori info  SCENE [OPTIONS]   print one JSON object (counts, rank, nullity)\n"
          "       elastori jacobian SCENE [OPTIONS] --out C.mtx   run the frames, write C at the final\n"
          "                state (Matrix Market) and beside it C_d0.mtx (the drag vector) and C_r.mtx\n"
          "                (the residual), internal units\n"
          "SCENE:   --miura MxN[:a,b,sector_deg,tilt_deg] | --eggbox MxN[:pitch,height]\n"
          "         | --fold FILE [--frame K]   add --flat for the flat (bifurcation) state\n"
          "OPTIONS: --support I,J,...  --anchor I,J,... (pinned where they are)\n"
          "         --drag I:X,Y,Z (repeatable; a target position)  --frames N (default 10)\n"
          "         --solver dense|sparse|cg (default: sparse; info: dense up to 400 vertices)\n"
          "         --threads N (the sparse back-end's factorization and solves on N threads; default 1)\n"
          "         --out FILE.fold  --obj FILE.obj  --json (stdout: exactly one JSON object; messages on stderr)\n"
          "         --preconditioner jacobi|factor (with --solver cg: jacobi, the matrix-free back-end (default);\n"
          "           factor, the kept LDL^T factor, which is the sparse back-end)\n"
          "         --tolerance T  --max-newton N  --sub-steps N  --max-step S (mean edge lengths)\n"
          "         --linear-tolerance T (sparse, cg)  --max-iterations N (cg: Krylov iterations per solve)\n"
          "         --force-density-scale S  --plain-projection  --rigid-panels\n"
          "         --time-budget MS (per frame, on the monotonic clock; a frame out of time ends TIME_LIMIT)\n"
          "         --fold-percent P (fold to P% of the targets: edges_foldAngle, or the Miura's rigid\n"
          "           angles from flat)  --fold-step P (largest continuation step, default 5)\n"
          "           --crease-stiffness K (default 0, or 1 with --fold-percent)\n"
          "           --panel-stiffness K (default 1)\n"
          "exit status: 0 converged (or folded to the asked percent), 1 internal error, 2 bad arguments\n"
          "         or input, 3 stopped short (a fold) or the last frame not converged (max newton, max\n"
          "         iterations, time limit, stalled, undone), 4 infeasible (contradicting constraints),\n"
          "         5 non-finite\n",
          f);
}

static void die(const char *arg, const char *why) {
    fprintf(stderr, "elastori: %s: %s\n", arg, why);
    exit(EXIT_BAD_INPUT);
}

/* a file that cannot be opened, read or written: the path and the system's reason */
static void die_file(const char *arg, const char *path, const char *what) {
    fprintf(stderr, "elastori: %s: cannot %s '%s': %s\n", arg, what, path, errno ? strerror(errno) : "unknown error");
    exit(EXIT_BAD_INPUT);
}

static void die_internal(const char *what) {
    fprintf(stderr, "elastori: %s\n", what);
    exit(EXIT_INTERNAL);
}

static double parse_double(const char *s, const char *arg) {
    char *end;
    double v;
    errno = 0;
    v = strtod(s, &end);
    if (end == s || *end || errno || !isfinite(v)) die(arg, "expected a finite number");
    return v;
}

static int parse_int(const char *s, const char *arg, int lo, int hi) {
    char *end;
    long v;
    errno = 0;
    v = strtol(s, &end, 10);
    if (end == s || *end || errno || v < lo || v > hi) die(arg, "expected an integer in range");
    return (int)v;
}

/* "a,b,c" into up to max numbers; returns the count */
static int parse_numbers(const char *s, double *out, int max, const char *arg) {
    char buf[512], *tok, *save = NULL;
    int n = 0;
    if (strlen(s) >= sizeof buf) die(arg, "value too long");
    strcpy(buf, s);
    for (tok = strtok_r(buf, ",", &save); tok; tok = strtok_r(NULL, ",", &save)) {
        if (n >= max) die(arg, "too many values");
        out[n++] = parse_double(tok, arg);
    }
    return n;
}

static int parse_ints(const char *s, int *out, int max, const char *arg) {
    char buf[65536], *tok, *save = NULL;
    int n = 0;
    if (strlen(s) >= sizeof buf) die(arg, "value too long");
    strcpy(buf, s);
    for (tok = strtok_r(buf, ",", &save); tok; tok = strtok_r(NULL, ",", &save)) {
        if (n >= max) die(arg, "too many values");
        out[n++] = parse_int(tok, arg, 0, 100000000);
    }
    if (!n) die(arg, "expected a list of vertex indices");
    return n;
}

/* "MxN[:p1,p2,...]" */
static void parse_grid(const char *s, elastori_scene_params *p, double *par, int maxpar, int *npar, const char *arg) {
    char buf[256], *colon, *x;
    if (strlen(s) >= sizeof buf) die(arg, "value too long");
    strcpy(buf, s);
    colon = strchr(buf, ':');
    if (colon) *colon = 0;
    x = strchr(buf, 'x');
    if (!x) die(arg, "expected MxN, e.g. 4x4");
    *x = 0;
    p->m = parse_int(buf, arg, 1, 2000);
    p->n = parse_int(x + 1, arg, 1, 2000);
    *npar = colon ? parse_numbers(colon + 1, par, maxpar, arg) : 0;
}

static const char *need(int argc, char **argv, int *i) {
    if (*i + 1 >= argc) die(argv[*i], "missing value");
    return argv[++*i];
}

static void parse(int argc, char **argv, options *o) {
    int i;
    memset(o, 0, sizeof *o);
    o->frames = 10;
    o->threads = 1;
    o->fold_percent = -1; o->crease_k = -1; o->panel_k = -1; o->preconditioner = -1;
    if (argc < 2) { usage(stderr); exit(2); }
    o->command = argv[1];
    if (!strcmp(o->command, "-h") || !strcmp(o->command, "--help")) { usage(stdout); exit(0); }
    if (strcmp(o->command, "solve") && strcmp(o->command, "info") && strcmp(o->command, "jacobian"))
        die(o->command, "unknown command (solve, info or jacobian)");
    for (i = 2; i < argc; ++i) {
        const char *a = argv[i];
        double par[8];
        int np;
        if (!strcmp(a, "--miura") || !strcmp(a, "--eggbox")) {
            if (o->have_scene) die(a, "only one SCENE");
            o->scene.kind = !strcmp(a, "--miura") ? ELASTORI_SCENE_MIURA : ELASTORI_SCENE_EGGBOX;
            parse_grid(need(argc, argv, &i), &o->scene, par, 4, &np, a);
            if (o->scene.kind == ELASTORI_SCENE_MIURA) {
                if (np > 0) o->scene.a = par[0];
                if (np > 1) o->scene.b = par[1];
                if (np > 2) o->scene.sector_deg = par[2];
                if (np > 3) { o->scene.tilt_deg = par[3]; if (par[3] == 0) o->scene.flat = 1; }
                if ((np > 0 && par[0] <= 0) || (np > 1 && par[1] <= 0) || (np > 2 && (par[2] <= 0 || par[2] >= 90)) ||
                    (np > 3 && (par[3] < 0 || par[3] >= 90)))
                    die(a, "need a, b > 0, 0 < sector < 90, 0 <= tilt < 90 (degrees)");
            } else {
                if (np > 2) die(a, "expected MxN[:pitch,height]");
                if (np > 0) { if (par[0] <= 0) die(a, "pitch must be > 0"); o->scene.pitch = par[0]; }
                if (np > 1) { o->scene.height = par[1]; if (par[1] == 0) o->scene.flat = 1; }
            }
            o->have_scene = 1;
        } else if (!strcmp(a, "--fold")) {
            if (o->have_scene) die(a, "only one SCENE");
            o->fold_path = need(argc, argv, &i);
            o->have_scene = 1;
        } else if (!strcmp(a, "--frame")) o->frame = parse_int(need(argc, argv, &i), a, 0, 1000000);
        else if (!strcmp(a, "--fold-percent")) {
            o->fold_percent = parse_double(need(argc, argv, &i), a);
            if (o->fold_percent < 0 || o->fold_percent > 100) die(a, "expected a percentage in [0, 100]");
        } else if (!strcmp(a, "--fold-step")) {
            o->fold_step = parse_double(need(argc, argv, &i), a);
            if (!(o->fold_step > 0 && o->fold_step <= 100)) die(a, "expected a percentage in (0, 100]");
        } else if (!strcmp(a, "--crease-stiffness")) {
            o->crease_k = parse_double(need(argc, argv, &i), a);
            if (o->crease_k < 0) die(a, "must be >= 0");
        } else if (!strcmp(a, "--panel-stiffness")) {
            o->panel_k = parse_double(need(argc, argv, &i), a);
            if (o->panel_k <= 0) die(a, "must be > 0");
        } else if (!strcmp(a, "--flat")) o->scene.flat = 1;
        else if (!strcmp(a, "--support")) o->nsupports = parse_ints(need(argc, argv, &i), o->supports, MAX_LIST, a);
        else if (!strcmp(a, "--anchor")) o->nanchors = parse_ints(need(argc, argv, &i), o->anchors, MAX_LIST, a);
        else if (!strcmp(a, "--drag")) {
            const char *v = need(argc, argv, &i), *colon = strchr(v, ':');
            char idx[32];
            if (!colon || colon - v >= (long)sizeof idx) die(a, "expected I:X,Y,Z");
            if (o->ndrags >= MAX_LIST) die(a, "too many drags");
            memcpy(idx, v, (size_t)(colon - v)); idx[colon - v] = 0;
            o->drags[o->ndrags].v = parse_int(idx, a, 0, 100000000);
            if (parse_numbers(colon + 1, o->drags[o->ndrags].p, 3, a) != 3) die(a, "expected I:X,Y,Z");
            o->ndrags++;
        } else if (!strcmp(a, "--frames")) o->frames = parse_int(need(argc, argv, &i), a, 0, 10000000);
        else if (!strcmp(a, "--threads")) o->threads = parse_int(need(argc, argv, &i), a, 1, 64);
        else if (!strcmp(a, "--solver")) {
            const char *v = need(argc, argv, &i);
            if (!strcmp(v, "cg")) o->solver = ELASTORI_SOLVER_CG;
            else if (!strcmp(v, "sparse")) o->solver = ELASTORI_SOLVER_SPARSE;
            else if (!strcmp(v, "dense")) o->solver = ELASTORI_SOLVER_DENSE;
            else die(a, "expected dense, sparse or cg");
            o->solver_set = 1;
        } else if (!strcmp(a, "--preconditioner")) {
            /* the iterative back-ends by their preconditioner: jacobi is the matrix-free back-end
               (no stored factor), factor the kept LDL^T of the sparse back-end (refinement
               preconditioned by a factor of an earlier state) */
            const char *v = need(argc, argv, &i);
            if (!strcmp(v, "jacobi")) o->preconditioner = ELASTORI_SOLVER_CG;
            else if (!strcmp(v, "factor")) o->preconditioner = ELASTORI_SOLVER_SPARSE;
            else die(a, "expected jacobi or factor");
        } else if (!strcmp(a, "--out")) o->out = need(argc, argv, &i);
        else if (!strcmp(a, "--obj")) o->obj = need(argc, argv, &i);
        else if (!strcmp(a, "--json")) o->json = 1;
        else if (!strcmp(a, "--tolerance")) {
            o->settings.tolerance = (elastori_real)parse_double(need(argc, argv, &i), a);
            if (!(o->settings.tolerance > 0)) die(a, "must be > 0");
        } else if (!strcmp(a, "--linear-tolerance")) {
            o->settings.linear_tolerance = (elastori_real)parse_double(need(argc, argv, &i), a);
            if (!(o->settings.linear_tolerance > 0 && o->settings.linear_tolerance < 1)) die(a, "must be in (0, 1)");
        } else if (!strcmp(a, "--max-iterations")) o->settings.max_iterations = parse_int(need(argc, argv, &i), a, 1, 100000000);
        else if (!strcmp(a, "--max-newton")) o->settings.max_newton = parse_int(need(argc, argv, &i), a, 1, 100000);
        else if (!strcmp(a, "--sub-steps")) o->settings.sub_steps = parse_int(need(argc, argv, &i), a, 1, 100000);
        else if (!strcmp(a, "--max-step")) {
            o->settings.max_step = (elastori_real)parse_double(need(argc, argv, &i), a);
            if (!(o->settings.max_step > 0)) die(a, "must be > 0");
        } else if (!strcmp(a, "--force-density-scale")) {
            o->settings.force_density_scale = (elastori_real)parse_double(need(argc, argv, &i), a);
            if (!(o->settings.force_density_scale > 0)) die(a, "must be > 0");
        } else if (!strcmp(a, "--time-budget")) {
            o->settings.time_budget = (elastori_real)(parse_double(need(argc, argv, &i), a) * 1e-3);
            if (!(o->settings.time_budget > 0)) die(a, "must be > 0 (milliseconds)");
            o->settings.clock = monotonic_seconds;
        } else if (!strcmp(a, "--plain-projection")) o->settings.plain_projection = 1;
        else if (!strcmp(a, "--rigid-panels")) o->rigid_panels = 1;
        else die(a, "unknown option (see elastori --help)");
    }
    if (!o->have_scene) die(o->command, "missing SCENE (--miura MxN, --eggbox MxN or --fold FILE)");
    if (o->frame && !o->fold_path) die("--frame", "needs --fold FILE");
    if (o->preconditioner >= 0) {
        if (o->solver != ELASTORI_SOLVER_CG) die("--preconditioner", "needs --solver cg (the dense and sparse back-ends are direct)");
        o->solver = (elastori_solver)o->preconditioner;
    }
}

static int write_file(void *user, const char *bytes, size_t len) {
    return fwrite(bytes, 1, len, (FILE *)user) == len ? 0 : 1;
}

/* C as coordinate real general, d0 and r as array real general: what other solvers read */
static void write_jacobian(elastori_model *m, const elastori_settings *s, const char *path, FILE *human) {
    int n = elastori_unknown_count(m), rows = elastori_equation_count(m), cnt = elastori_jacobian_triplets(m, NULL, NULL, NULL, NULL, 0), i;
    int *ri = (int *)malloc(sizeof(int) * (size_t)(cnt + 1)), *ci = (int *)malloc(sizeof(int) * (size_t)(cnt + 1));
    elastori_real *v = (elastori_real *)malloc(sizeof(elastori_real) * (size_t)(cnt + 1));
    elastori_real *d0 = (elastori_real *)malloc(sizeof(elastori_real) * (size_t)n),
                  *r = (elastori_real *)malloc(sizeof(elastori_real) * (size_t)rows);
    char stem[1024], name[1100];
    FILE *fp;
    size_t len = strlen(path);
    if (!ri || !ci || !v || !d0 || !r) die_internal("jacobian: out of memory");
    if (len >= sizeof stem) die("--out", "path too long");
    strcpy(stem, path);
    if (len > 4 && !strcmp(stem + len - 4, ".mtx")) stem[len - 4] = 0;
    elastori_jacobian_triplets(m, NULL, ri, ci, v, cnt);
    elastori_drag_vector(m, s, d0);
    elastori_residual(m, NULL, r);
    errno = 0;
    if (!(fp = fopen(path, "w"))) die_file("--out", path, "open for writing");
    fprintf(fp, "%%%%MatrixMarket matrix coordinate real general\n%% elastori: C = dr/dz at the final state\n%d %d %d\n", rows, n, cnt);
    for (i = 0; i < cnt; ++i) fprintf(fp, "%d %d %.17g\n", ri[i] + 1, ci[i] + 1, (double)v[i]);
    if (fclose(fp)) die_file("--out", path, "write");
    snprintf(name, sizeof name, "%s_d0.mtx", stem);
    if (!(fp = fopen(name, "w"))) die_file("--out", name, "open for writing");
    fprintf(fp, "%%%%MatrixMarket matrix array real general\n%% elastori: drag vector d0 (unknowns)\n%d 1\n", n);
    for (i = 0; i < n; ++i) fprintf(fp, "%.17g\n", (double)d0[i]);
    if (fclose(fp)) die_file("--out", path, "write");
    snprintf(name, sizeof name, "%s_r.mtx", stem);
    if (!(fp = fopen(name, "w"))) die_file("--out", name, "open for writing");
    fprintf(fp, "%%%%MatrixMarket matrix array real general\n%% elastori: residual r (equations)\n%d 1\n", rows);
    for (i = 0; i < rows; ++i) fprintf(fp, "%.17g\n", (double)r[i]);
    if (fclose(fp)) die_file("--out", path, "write");
    fprintf(human, "wrote %s (%d x %d, %d non-zeros) and %s_d0.mtx, %s_r.mtx\n", path, rows, n, cnt, stem, stem);
    free(ri); free(ci); free(v); free(d0); free(r);
}

static void print_info_json(const elastori_info *info, int frames, int iterations) {
    printf("{\"status\": \"%s\", \"frames\": %d, \"newton_iterations\": %d, \"factorizations\": %d, \"refinements\": %d, \"rank\": %d, "
           "\"nullity\": %d, "
           "\"equilibrium_residual\": %.3e, \"length_residual\": %.3e, \"anchor_residual\": %.3e, "
           "\"rigid_residual\": %.3e, \"drag_applied\": %.3e, \"drag_projected\": %.3e}\n",
           elastori_status_string(info->status), frames, iterations, info->factorizations, info->refinements, info->rank, info->nullity,
           (double)info->equilibrium_residual, (double)info->length_residual, (double)info->anchor_residual, (double)info->rigid_residual,
           (double)info->drag_applied, (double)info->drag_projected);
}

/* The negative-curvature count of the state (0: stable) from a dense model of the same mesh
   and rest angles when m's back-end does not count it, up to DENSE_RANK_MAX_VERTICES; -1 if
   unknown. */
static int negative_curvature(elastori_model *m, const elastori_model_desc *desc, const elastori_settings *s, int known) {
    elastori_model_desc d = *desc;
    elastori_model *twin;
    elastori_real *z;
    int neg = -1, v, e;
    if (known >= 0 || elastori_vertex_count(m) > DENSE_RANK_MAX_VERTICES) return known;
    d.solver = ELASTORI_SOLVER_DENSE;
    d.max_anchors = desc->max_anchors;
    if (elastori_model_create(&d, NULL, &twin, NULL) != ELASTORI_OK) return -1;
    for (e = 0; e < elastori_edge_count(m); ++e) { /* a fold has moved them from the desc's */
        elastori_edge_kind kind;
        elastori_real rest;
        elastori_edge_info(m, e, NULL, NULL, &kind, NULL, &rest);
        if (kind != ELASTORI_EDGE_BOUNDARY) elastori_set_rest_angle(twin, e, rest);
    }
    z = (elastori_real *)malloc(sizeof *z * (size_t)elastori_unknown_count(m));
    if (z) {
        elastori_real *x = (elastori_real *)malloc(sizeof *x * 3 * (size_t)elastori_vertex_count(m));
        if (x) {
            elastori_get_positions(m, x);
            for (v = 0; v < elastori_vertex_count(m); ++v) {
                if (elastori_is_support(m, v)) elastori_set_support(twin, v, 1);
                if (elastori_is_anchor(m, v)) elastori_set_anchor(twin, v, x + 3 * v);
            }
            free(x);
        }
        elastori_get_z(m, z);
        if (elastori_set_z(twin, z) != ELASTORI_OK || elastori_stability(twin, s, &neg) != ELASTORI_OK) neg = -1;
        free(z);
    }
    elastori_model_destroy(twin);
    return neg;
}

/* a drag the constraints take (almost) all of: the dragged vertices cannot move */
static int drag_blocked(const elastori_info *info) {
    return info->drag_applied > 0 && !(info->drag_projected > 1e-6 * info->drag_applied);
}

/* What a run works on: the model's desc with the arrays it points into (a FOLD file's or a
   generated scene's), and the target angles of a fold (has_target NULL: every edge). */
typedef struct scene {
    elastori_model_desc desc;
    elastori_fold fold;
    elastori_real *coords;
    int *sizes, *fv;
    int nv, fold_file;
    elastori_real *targets;
    unsigned char *has_target;
} scene;

static void read_fold_file(const options *o, scene *sc) {
    FILE *fp;
    long len = 0;
    char *text;
    elastori_error err;
    errno = 0;
    if (!(fp = fopen(o->fold_path, "rb"))) die_file("--fold", o->fold_path, "open");
    if (fseek(fp, 0, SEEK_END) != 0 || (len = ftell(fp)) < 0 || fseek(fp, 0, SEEK_SET) != 0) die_file("--fold", o->fold_path, "read");
    if (!(text = (char *)malloc((size_t)len + 1))) die_internal("out of memory reading the FOLD file");
    if (fread(text, 1, (size_t)len, fp) != (size_t)len) die_file("--fold", o->fold_path, "read");
    fclose(fp);
    if (elastori_fold_read(text, (size_t)len, o->frame, NULL, &sc->fold, &err) != ELASTORI_OK) die("--fold", err.message);
    free(text);
    elastori_fold_desc(&sc->fold, o->crease_k >= 0 ? o->crease_k : (o->fold_percent >= 0 ? 1 : 0), o->panel_k > 0 ? o->panel_k : 1,
                       &sc->desc);
    sc->nv = sc->fold.vertex_count;
    sc->fold_file = 1;
}

/* The options every scene's desc takes: rigid panels, the back-end, room for the anchors. */
static void apply_desc_options(const options *o, elastori_model_desc *desc) {
    if (o->rigid_panels) desc->diagonal_kind = ELASTORI_EDGE_RIGID;
    desc->solver = o->solver;
    desc->max_anchors = o->nanchors > 16 ? o->nanchors : 0;
}

static void generate_scene(const elastori_scene_params *p, const options *o, scene *sc) {
    elastori_error err;
    if (elastori_scene_generate(p, sc->coords, sc->sizes, sc->fv, &sc->desc, &err) != ELASTORI_OK) die("SCENE", err.message);
    if (o->crease_k >= 0 || o->fold_percent >= 0) sc->desc.crease_stiffness = (elastori_real)(o->crease_k >= 0 ? o->crease_k : 1);
    if (o->panel_k > 0) sc->desc.bending_stiffness = (elastori_real)o->panel_k;
    apply_desc_options(o, &sc->desc);
}

/* A Miura-ori folded from flat: its targets are the rigid fold angles of the generated
   (folded) form, and the run starts from the flat one. */
static void miura_targets(options *o, scene *sc) {
    elastori_model *folded;
    elastori_scene_params flat = o->scene;
    elastori_error err;
    if (elastori_model_create(&sc->desc, NULL, &folded, &err) != ELASTORI_OK) die("SCENE", err.message);
    sc->targets = (elastori_real *)malloc(sizeof *sc->targets * (size_t)elastori_edge_count(folded));
    if (!sc->targets) die_internal("out of memory");
    elastori_get_fold_angles(folded, sc->targets);
    elastori_model_destroy(folded);
    flat.flat = 1;
    generate_scene(&flat, o, sc);
}

/* The desc of the FOLD file or the generated scene, with the back-end chosen. */
static void load_scene(options *o, scene *sc) {
    elastori_error err;
    int nf, ni;
    if (o->fold_path) read_fold_file(o, sc);
    else {
        if (o->fold_percent >= 0 && o->scene.kind == ELASTORI_SCENE_MIURA) o->scene.flat = 0; /* targets from the folded form */
        if (elastori_scene_counts(&o->scene, &sc->nv, &nf, &ni, &err) != ELASTORI_OK) die("SCENE", err.message);
        sc->coords = (elastori_real *)malloc(sizeof *sc->coords * 3 * (size_t)sc->nv);
        sc->sizes = (int *)malloc(sizeof *sc->sizes * (size_t)nf);
        sc->fv = (int *)malloc(sizeof *sc->fv * (size_t)ni);
        if (!sc->coords || !sc->sizes || !sc->fv) die_internal("out of memory");
    }
    /* the back-end by size: sparse is the fastest at every size measured (bench/RESULTS.md);
       info's rank by the dense one where it is affordable, the exact reference */
    if (!o->solver_set)
        o->solver = !strcmp(o->command, "info") && sc->nv <= DENSE_RANK_MAX_VERTICES ? ELASTORI_SOLVER_DENSE : ELASTORI_SOLVER_SPARSE;
    if (o->fold_path) apply_desc_options(o, &sc->desc);
    else {
        generate_scene(&o->scene, o, sc);
        if (o->fold_percent >= 0 && o->scene.kind == ELASTORI_SCENE_MIURA) miura_targets(o, sc);
    }
}

/* The model with the file's state and targets, the supports, anchors and drags asked for. */
static elastori_model *make_model(const options *o, scene *sc) {
    elastori_model *m;
    elastori_error err;
    elastori_real *x;
    int i;
    if (elastori_model_create(&sc->desc, NULL, &m, &err) != ELASTORI_OK) die("SCENE", err.message);
    if (sc->fold_file) {
        if (elastori_fold_apply(m, &sc->fold) != ELASTORI_OK) die("--fold", elastori_model_error(m));
        /* the file's targets in the model's edge numbering */
        sc->targets = (elastori_real *)malloc(sizeof *sc->targets * (size_t)elastori_edge_count(m));
        sc->has_target = (unsigned char *)malloc((size_t)elastori_edge_count(m));
        if (!sc->targets || !sc->has_target) die_internal("out of memory");
        elastori_fold_targets(m, &sc->fold, sc->targets, sc->has_target);
    }
    for (i = 0; i < o->nsupports; ++i)
        if (elastori_set_support(m, o->supports[i], 1) != ELASTORI_OK) die("--support", elastori_model_error(m));
    if (!(x = (elastori_real *)malloc(sizeof *x * 3 * (size_t)sc->nv))) die_internal("out of memory");
    elastori_get_positions(m, x);
    for (i = 0; i < o->nanchors; ++i) {
        if (o->anchors[i] >= sc->nv) die("--anchor", "vertex index out of range");
        if (elastori_set_anchor(m, o->anchors[i], x + 3 * o->anchors[i]) != ELASTORI_OK) die("--anchor", elastori_model_error(m));
    }
    free(x);
    for (i = 0; i < o->ndrags; ++i) {
        elastori_real p[3];
        p[0] = (elastori_real)o->drags[i].p[0]; p[1] = (elastori_real)o->drags[i].p[1]; p[2] = (elastori_real)o->drags[i].p[2];
        if (elastori_set_drag(m, o->drags[i].v, p) != ELASTORI_OK) die("--drag", elastori_model_error(m));
    }
    return m;
}

/* info: one JSON object of counts, rank and nullity (null where the back-end has no rank). */
static void print_counts(elastori_model *m, const options *o) {
    int rank, nullity;
    char rs[32] = "null", ns[32] = "null";
    if (elastori_rank(m, &o->settings, &rank, &nullity) == ELASTORI_OK) {
        snprintf(rs, sizeof rs, "%d", rank);
        snprintf(ns, sizeof ns, "%d", nullity);
    } else {
        fprintf(stderr, "elastori: info: rank and nullity left out (null): %s\n", elastori_model_error(m));
    }
    printf("{\"vertices\": %d, \"edges\": %d, \"triangles\": %d, \"hinges\": %d, \"active_hinges\": %d, "
           "\"supports\": %d, \"anchors\": %d, \"unknowns\": %d, \"equations\": %d, \"rank\": %s, \"nullity\": %s, "
           "\"solver\": \"%s\", \"memory_bytes\": %lu}\n",
           elastori_vertex_count(m), elastori_edge_count(m), elastori_triangle_count(m), elastori_hinge_count(m),
           elastori_active_hinge_count(m), o->nsupports, o->nanchors, elastori_unknown_count(m), elastori_equation_count(m), rs, ns,
           o->solver == ELASTORI_SOLVER_DENSE ? "dense" : o->solver == ELASTORI_SOLVER_SPARSE ? "sparse" : "cg",
           (unsigned long)elastori_model_memory(m));
}

/* How a fold ended against its targets: the driven creases, the worst angle error, creases on
   the wrong side, hinges beyond 180 degrees. */
typedef struct fold_report {
    int driven, wrong_sign, through;
    double worst;
} fold_report;

static fold_report measure_fold(elastori_model *m, const scene *sc, elastori_real reached) {
    fold_report f = {0, 0, 0, 0};
    int e, ne = elastori_edge_count(m);
    elastori_real *ang = (elastori_real *)malloc(sizeof *ang * (size_t)ne);
    if (!ang) die_internal("out of memory");
    elastori_get_fold_angles(m, ang);
    for (e = 0; e < ne; ++e) {
        elastori_edge_kind kind = ELASTORI_EDGE_BOUNDARY;
        elastori_real k = 0;
        if (sc->has_target && !sc->has_target[e]) continue;
        elastori_edge_info(m, e, NULL, NULL, &kind, &k, NULL);
        if (kind != ELASTORI_EDGE_CREASE || !(k > 0)) continue;
        f.driven++;
        if (fabs(ang[e] - sc->targets[e] * reached / 100) > f.worst) f.worst = fabs(ang[e] - sc->targets[e] * reached / 100);
        /* a mountain (negative target) folded as a valley, or the other way round */
        if (reached > 0 && sc->targets[e] * ang[e] < 0) f.wrong_sign++;
    }
    /* an angle beyond +-180 degrees: the two faces have passed through each other (self-contact is not modelled) */
    for (e = 0; e < ne; ++e) if (fabs(ang[e]) > 180 + 1e-6) f.through++;
    free(ang);
    return f;
}

static int sheet_is_flat(elastori_model *m) {
    int e, ne = elastori_edge_count(m), flat = 1;
    elastori_real *ang = (elastori_real *)malloc(sizeof *ang * (size_t)ne);
    if (!ang) die_internal("out of memory");
    elastori_get_fold_angles(m, ang);
    for (e = 0; e < ne; ++e) if (fabs(ang[e]) > 1e-6) flat = 0;
    free(ang);
    return flat;
}

/* --fold-percent: folds to the asked share of the targets and reports it (people's lines on
   human, the JSON document on stdout under --json). Returns 1 when the fold stopped short. */
static int run_fold(elastori_model *m, const options *o, const scene *sc, elastori_info *info, FILE *human) {
    elastori_real reached = 0;
    elastori_closure closure;
    double t0 = monotonic_seconds(NULL), seconds;
    int flat_start;
    const char *stopped = NULL;
    fold_report f;
    if (!sc->targets) die("--fold-percent", "the scene has no target angles (edges_foldAngle)");
    flat_start = sheet_is_flat(m);
    if (elastori_actuate(m, sc->targets, sc->has_target, 0, (elastori_real)o->fold_percent, (elastori_real)o->fold_step, &o->settings,
                         &reached, info) != ELASTORI_OK)
        die("--fold-percent", elastori_model_error(m));
    seconds = monotonic_seconds(NULL) - t0;
    if (info->status == ELASTORI_STATUS_CONVERGED)
        info->negative_curvature = negative_curvature(m, &sc->desc, &o->settings, info->negative_curvature);
    f = measure_fold(m, sc, reached);
    if (!f.driven) die("--fold-percent", "no crease has a target angle (the file has no edges_foldAngle, or --crease-stiffness is 0)");
    fprintf(human,
            "folded to %.4g%% of the targets (asked %.4g%%) in %.3g s: %d creases, worst |angle - target| %.3g degrees, %d on the "
            "wrong side; %s\n",
            (double)reached, o->fold_percent, seconds, f.driven, f.worst, f.wrong_sign,
            info->negative_curvature == 0  ? "stable"
            : info->negative_curvature > 0 ? "UNSTABLE (negative curvature)"
                                           : "stability unknown");
    if (f.through)
        fprintf(human, "%d hinges are folded beyond 180 degrees: the sheet passes through itself there (self-contact is not modelled)\n",
                f.through);
    /* are the asked angles a rigid state at all? (if not, only an elastic compromise exists) */
    elastori_check_target_closure(m, sc->targets, sc->has_target, (elastori_real)o->fold_percent, 0, &closure);
    if (closure.checked == 0)
        fprintf(human, "rigid loop closure of the targets at %.4g%%: no interior vertex has an angle on every edge\n", o->fold_percent);
    else
        fprintf(human, "rigid loop closure of the targets at %.4g%%: %d of %d interior vertices do not close (worst %.2g at vertex %d)%s\n",
                o->fold_percent, closure.open, closure.checked, (double)closure.worst_error, closure.worst_vertex,
                closure.open ? ": no state with flat panels has these angles" : "");
    if (reached < o->fold_percent) {
        /* where the pattern cannot go on: no continuation step converged from here */
        stopped = reached == 0 && flat_start ? "flat start" : "on the way";
        fprintf(human, "stopped at %.4g%%: %s\n", (double)reached,
                reached == 0 && flat_start ? "no step off the flat sheet converged (the flat sheet is a bifurcation point)"
                                           : "no continuation step converged from there (a lock or a bifurcation)");
    }
    if (o->json)
        printf("{\"fold_percent_reached\": %.6g, \"fold_percent_asked\": %.6g, \"creases\": %d, \"worst_angle_error_deg\": %.4g, "
               "\"status\": \"%s\", "
               "\"wrong_sign\": %d, \"through_itself\": %d, \"negative_curvature\": %d, \"seconds\": %.4g, \"newton_iterations\": %d, "
               "\"factorizations\": %d, "
               "\"equilibrium_residual\": %.3e, \"length_residual\": %.3e, \"energy\": %.6g, "
               "\"closure_checked\": %d, \"closure_open\": %d, \"closure_worst\": %.4g, \"stopped\": %s%s%s}\n",
               (double)reached, o->fold_percent, f.driven, f.worst, elastori_status_string(info->status), f.wrong_sign, f.through,
               info->negative_curvature, seconds, info->newton_iterations, info->factorizations, (double)info->equilibrium_residual,
               (double)info->length_residual, (double)elastori_bending_energy(m), closure.checked, closure.open,
               (double)closure.worst_error, stopped ? "\"" : "", stopped ? stopped : "null", stopped ? "\"" : "");
    return reached < o->fold_percent;
}

/* --out, --obj and the jacobian command's files. */
static void write_outputs(elastori_model *m, const options *o, FILE *human) {
    FILE *fp;
    if (!strcmp(o->command, "jacobian")) {
        if (!o->out) die("jacobian", "needs --out FILE.mtx");
        write_jacobian(m, &o->settings, o->out, human);
    } else if (o->out) {
        errno = 0;
        if (!(fp = fopen(o->out, "wb"))) die_file("--out", o->out, "open for writing");
        if (elastori_fold_write(m, write_file, fp, "elastori 0.7.6") != ELASTORI_OK || fclose(fp) != 0) die_file("--out", o->out, "write");
    }
    if (o->obj) {
        errno = 0;
        if (!(fp = fopen(o->obj, "wb"))) die_file("--obj", o->obj, "open for writing");
        if (elastori_obj_write(m, write_file, fp) != ELASTORI_OK || fclose(fp) != 0) die_file("--obj", o->obj, "write");
    }
}

/* The last frame's status, its residuals and the supports' reactions, for people. */
static void print_frames(elastori_model *m, const options *o, const elastori_info *info, int iterations, int nv) {
    int i;
    elastori_real *R = (elastori_real *)malloc(sizeof *R * 3 * (size_t)nv);
    if (!R) die_internal("out of memory");
    elastori_get_reactions(m, R);
    printf("status %s after %d frames (%d Newton iterations); equilibrium %.2e, lengths %.2e\n", elastori_status_string(info->status),
           o->frames, iterations, (double)info->equilibrium_residual, (double)info->length_residual);
    if (drag_blocked(info))
        printf("the drag moved nothing (projected %.2g of %.2g): the supports and anchors leave the dragged vertices no freedom"
               " (nullity %d; supports add 3 freedoms each, anchors take 3 away)\n",
               (double)info->drag_projected, (double)info->drag_applied, info->nullity);
    for (i = 0; i < nv; ++i)
        if (elastori_is_support(m, i))
            printf("  support %4d  reaction (% .6e, % .6e, % .6e)\n", i, (double)R[3 * i], (double)R[3 * i + 1], (double)R[3 * i + 2]);
    free(R);
}

static int exit_code(elastori_status status, int fold_short) {
    switch (status) {
    case ELASTORI_STATUS_CONVERGED: return fold_short ? EXIT_STOPPED : EXIT_CONVERGED;
    case ELASTORI_STATUS_INFEASIBLE: return EXIT_INFEASIBLE;
    case ELASTORI_STATUS_NON_FINITE: return EXIT_NON_FINITE;
    default: return EXIT_STOPPED;
    }
}

int main(int argc, char **argv) {
    options o;
    scene sc;
    elastori_model *m;
    elastori_info info;
    int f, iterations = 0, fold_short = 0;
    FILE *human = stdout; /* what people read: stderr under --json */
    tp_pool pool;
    parse(argc, argv, &o);
    memset(&sc, 0, sizeof sc);
    load_scene(&o, &sc);
    if (tp_pool_start(&pool, o.threads) != 0) die_internal("cannot start the worker threads");
    if (o.threads > 1) {
        sc.desc.worker_count = o.threads;
        sc.desc.enqueue_task = tp_enqueue; sc.desc.finish_task = tp_finish; sc.desc.user_task_context = &pool;
    }
    m = make_model(&o, &sc);
    memset(&info, 0, sizeof info);
    if (!strcmp(o.command, "info")) {
        print_counts(m, &o);
        info.status = ELASTORI_STATUS_CONVERGED;
    } else {
        if (elastori_evaluate(m, &o.settings, &info) != ELASTORI_OK) die("settings", elastori_model_error(m));
        human = o.json ? stderr : stdout;
        if (o.fold_percent >= 0) {
            fold_short = run_fold(m, &o, &sc, &info, human);
            o.frames = 0;
        }
        for (f = 0; f < o.frames; ++f) {
            if (elastori_step(m, &o.settings, &info) != ELASTORI_OK) die("settings", elastori_model_error(m));
            iterations += info.newton_iterations;
            if (info.status == ELASTORI_STATUS_NON_FINITE) break;
        }
        write_outputs(m, &o, human);
        if (o.fold_percent < 0) { /* a fold wrote its JSON document above */
            if (o.json) print_info_json(&info, o.frames, iterations);
            else print_frames(m, &o, &info, iterations, sc.nv);
        }
    }
    elastori_model_destroy(m);
    tp_pool_stop(&pool);
    elastori_fold_free(&sc.fold);
    free(sc.coords); free(sc.sizes); free(sc.fv); free(sc.targets); free(sc.has_target);
    return exit_code(info.status, fold_short);
}
