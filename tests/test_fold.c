/* FOLD in and out: real files from other tools (../shared/fold, skipped when absent), the
   round trip, faces rebuilt from the edge graph, frames, bad input, and folding to targets. */
#define ELASTORI_IMPLEMENTATION
#include "test_util.h"
#include "harness.h"
#include <dirent.h>
#include <locale.h>

HARNESS_STATE

/* a solved state's residuals: the default tolerance of the real type */
#ifdef ELASTORI_FLOAT
#define TOL 2e-5
#else
#define TOL 1e-12
#endif

#ifndef FOLD_DIR
#define FOLD_DIR "../shared/fold"
#endif

static char *slurp(const char *path, size_t *len) {
    FILE *f = fopen(path, "rb");
    long n;
    char *b;
    if (!f) return NULL;
    fseek(f, 0, SEEK_END); n = ftell(f); fseek(f, 0, SEEK_SET);
    b = (char *)malloc((size_t)n + 1);
    if (fread(b, 1, (size_t)n, f) != (size_t)n) { fclose(f); free(b); return NULL; }
    fclose(f);
    b[n] = 0;
    *len = (size_t)n;
    return b;
}

typedef struct membuf {
    char *p;
    size_t n, cap;
} membuf;
static int mem_write(void *user, const char *bytes, size_t len) {
    membuf *b = (membuf *)user;
    if (b->n + len > b->cap) {
        size_t cap = (b->n + len) * 2;
        char *p = (char *)realloc(b->p, cap);
        if (!p) return 1;
        b->p = p; b->cap = cap;
    }
    memcpy(b->p + b->n, bytes, len);
    b->n += len;
    return 0;
}

static elastori_model *model_from_text(const char *text, size_t len, int frame, elastori_solver solver, elastori_fold *fold,
                                       elastori_error *err) {
    elastori_model_desc d = {0};
    elastori_model *m = NULL;
    if (elastori_fold_read(text, len, frame, NULL, fold, err) != ELASTORI_OK) return NULL;
    elastori_fold_desc(fold, 1, 1, &d);
    d.solver = solver;
    if (elastori_model_create(&d, NULL, &m, err) != ELASTORI_OK) { elastori_fold_free(fold); return NULL; }
    elastori_fold_apply(m, fold);
    return m;
}

/* ../shared/fold/NAME.fold as a model on the given back-end, with its targets in *tg and *has
   (edge_count entries each, malloc'd). NULL when the file is absent (*absent = 1) or does not
   build (*absent = 0). */
static elastori_model *shared_model(const char *name, elastori_solver solver, elastori_fold *f, real **tg, unsigned char **has,
                                    int *absent) {
    char path[256];
    size_t len;
    char *t;
    elastori_error err;
    elastori_model *m;
    int ne;
    snprintf(path, sizeof path, "%s/%s.fold", FOLD_DIR, name);
    t = slurp(path, &len);
    *absent = t == NULL;
    if (!t) return NULL;
    m = model_from_text(t, len, 0, solver, f, &err);
    free(t);
    if (!m) return NULL;
    ne = elastori_edge_count(m);
    *tg = (real *)malloc(sizeof(real) * (size_t)ne);
    *has = (unsigned char *)malloc((size_t)ne);
    elastori_fold_targets(m, f, *tg, *has);
    return m;
}

/* The next .fold file of the shared folder: 1 with its name and text (NULL if unreadable), 0 at
   the end. */
static int next_shared_file(DIR *dir, const char **name, char **text, size_t *len) {
    struct dirent *de;
    while ((de = readdir(dir))) {
        char path[512];
        if (!strstr(de->d_name, ".fold")) continue;
        snprintf(path, sizeof path, "%s/%s", FOLD_DIR, de->d_name);
        *name = de->d_name;
        *text = slurp(path, len);
        return 1;
    }
    return 0;
}

static void test_shared_files_load_or_are_refused(void) {
    DIR *dir = opendir(FOLD_DIR);
    const char *name;
    char *text;
    size_t len;
    int loaded = 0, refused = 0;
    if (!dir) SKIP("../shared/fold is absent");
    while (next_shared_file(dir, &name, &text, &len)) {
        elastori_fold fold;
        elastori_error err;
        elastori_model *m;
        CHECK(text != NULL);
        if (!text) continue;
        err.message[0] = 0;
        m = model_from_text(text, len, 0, ELASTORI_SOLVER_SPARSE, &fold, &err);
        if (m) {
            elastori_info info;
            loaded++;
            CHECK_EQ_INT(elastori_vertex_count(m), fold.vertex_count);
            CHECK(elastori_edge_count(m) >= fold.edge_count);
            CHECK_EQ_INT(elastori_evaluate(m, NULL, &info), ELASTORI_OK);
            CHECK_LE(info.length_residual, 1e-12); /* the file's own state is the rest state */
            elastori_model_destroy(m);
            elastori_fold_free(&fold);
        } else {
            refused++;
            printf("    %s refused: %s\n", name, err.message);
            CHECK(strlen(err.message) > 10);
        }
        free(text);
    }
    closedir(dir);
    printf("    %d files loaded, %d refused with a message\n", loaded, refused);
    CHECK(loaded >= 20);
}

/* read, write, read again: the same model */
static void round_trip(const char *text, size_t len, const char *name) {
    elastori_fold f1, f2;
    elastori_error err;
    elastori_model *m1 = model_from_text(text, len, 0, ELASTORI_SOLVER_DENSE, &f1, &err), *m2;
    membuf out = {NULL, 0, 0};
    int e, v;
    real *x1, *x2;
    if (!m1) { printf("    %s: %s\n", name, err.message); CHECK(0); return; }
    elastori_set_support(m1, 0, 1);
    CHECK_EQ_INT(elastori_fold_write(m1, mem_write, &out, "elastori test"), ELASTORI_OK);
    m2 = model_from_text(out.p, out.n, 0, ELASTORI_SOLVER_DENSE, &f2, &err);
    if (!m2) {
        printf("    %s (written): %s\n", name, err.message);
        CHECK(0);
        elastori_model_destroy(m1);
        elastori_fold_free(&f1);
        free(out.p);
        return;
    }
    CHECK_EQ_INT(elastori_vertex_count(m2), elastori_vertex_count(m1));
    CHECK_EQ_INT(elastori_edge_count(m2), elastori_edge_count(m1));
    CHECK_EQ_INT(elastori_triangle_count(m2), elastori_triangle_count(m1));
    CHECK_EQ_INT(elastori_unknown_count(m2), elastori_unknown_count(m1));
    for (e = 0; e < elastori_edge_count(m1); ++e) {
        int u, w, e2;
        elastori_edge_kind k1 = ELASTORI_EDGE_DEFAULT, k2 = ELASTORI_EDGE_BOUNDARY;
        real s1 = 0, s2 = -1, r1 = 0, r2 = -1;
        elastori_edge_info(m1, e, &u, &w, &k1, &s1, &r1);
        e2 = elastori_find_edge(m2, u, w);
        CHECK(e2 >= 0);
        if (e2 < 0) continue;
        elastori_edge_info(m2, e2, NULL, NULL, &k2, &s2, &r2);
        CHECK_EQ_INT(k2, k1);
        CHECK(s1 == s2 && r1 == r2);
    }
    x1 = (real *)malloc(sizeof(real) * 3 * (size_t)elastori_vertex_count(m1));
    x2 = (real *)malloc(sizeof(real) * 3 * (size_t)elastori_vertex_count(m1));
    elastori_get_positions(m1, x1);
    elastori_get_positions(m2, x2);
    {
        /* positions live in mean edge lengths from the centroid: the round trip is exact to a
           few ulps of the model's size, not bit for bit */
        double size = vmaxabs(x1, 3 * elastori_vertex_count(m1)), worst = 0;
        for (v = 0; v < 3 * elastori_vertex_count(m1); ++v) if (fabs(x1[v] - x2[v]) > worst) worst = fabs(x1[v] - x2[v]);
        CHECK_LE(worst, 1e-14 * (size > 1 ? size : 1));
    }
    for (v = 0; v < elastori_vertex_count(m1); ++v) CHECK_EQ_INT(elastori_is_support(m2, v), elastori_is_support(m1, v));
    free(x1); free(x2); free(out.p);
    elastori_model_destroy(m1); elastori_model_destroy(m2);
    elastori_fold_free(&f1); elastori_fold_free(&f2);
}

static const char *square_base =
    "{\"file_spec\": 1.2, \"vertices_coords\": [[0,0],[0,4],[4,4],[4,0],[2,2],[0,2],[4,2],[2,0],[2,4]],\n"
    " \"edges_vertices\": [[0,5],[1,8],[2,6],[3,7],[0,4],[1,4],[4,3],[4,2],[5,1],[6,3],[5,4],[4,6],[7,0],[8,2],[7,4],[4,8]],\n"
    " \"edges_assignment\": [\"B\",\"B\",\"B\",\"B\",\"M\",\"M\",\"M\",\"M\",\"B\",\"B\",\"V\",\"V\",\"B\",\"B\",\"V\",\"V\"],\n"
    " \"edges_foldAngle\": [0,0,0,0,-180,-180,-180,-180,0,0,90,90,0,0,90,90]}\n";

static void test_round_trip(void) {
    size_t len;
    char *t = slurp(FOLD_DIR "/ethsim_herringbone.fold", &len);
    round_trip(square_base, strlen(square_base), "square base (faces rebuilt)");
    if (!t) SKIP("../shared/fold is absent (the built-in square base passed)");
    round_trip(t, len, "ethsim_herringbone");
    free(t);
    t = slurp(FOLD_DIR "/edemaine_box.fold", &len);
    if (t) { round_trip(t, len, "edemaine_box"); free(t); }
}

/* The host's LC_NUMERIC (GUI toolkits set it) must not leak into the file: written under a
   decimal-comma locale, read back under "C" and under that locale, the state is the same. */
static void test_decimal_comma_locale(void) {
    static const char *names[] = {"de_DE.UTF-8", "de_DE.utf8", "de_DE", "fr_FR.UTF-8", "fr_FR.utf8", "nl_NL.UTF-8", "C.UTF-8"};
    elastori_fold f1, f2;
    elastori_error err;
    elastori_model *m1, *m2;
    membuf out = {NULL, 0, 0};
    const char *got = NULL;
    real *x1, *x2;
    double worst = 0;
    int i, nv;
    for (i = 0; i < (int)(sizeof names / sizeof names[0]) && !got; ++i)
        if (setlocale(LC_NUMERIC, names[i]) && strcmp(localeconv()->decimal_point, ",") == 0) got = names[i];
    if (!got) { setlocale(LC_NUMERIC, "C"); SKIP("no decimal-comma locale installed (.ci/run generates de_DE.UTF-8)"); }
    /* the square base at a quarter of its size: coordinates 0.625 and 1.25 */
    static const char *quarter =
        "{\"file_spec\": 1.2, \"vertices_coords\": "
        "[[0,0],[0,1.25],[1.25,1.25],[1.25,0],[0.625,0.625],[0,0.625],[1.25,0.625],[0.625,0],[0.625,1.25]],\n"
        " \"edges_vertices\": [[0,5],[1,8],[2,6],[3,7],[0,4],[1,4],[4,3],[4,2],[5,1],[6,3],[5,4],[4,6],[7,0],[8,2],[7,4],[4,8]],\n"
        " \"edges_assignment\": [\"B\",\"B\",\"B\",\"B\",\"M\",\"M\",\"M\",\"M\",\"B\",\"B\",\"V\",\"V\",\"B\",\"B\",\"V\",\"V\"]}\n";
    m1 = model_from_text(quarter, strlen(quarter), 0, ELASTORI_SOLVER_DENSE, &f1, &err);
    CHECK(m1 != NULL);
    if (!m1) { setlocale(LC_NUMERIC, "C"); return; }
    CHECK_EQ_INT(elastori_fold_write(m1, mem_write, &out, "elastori test"), ELASTORI_OK);
    mem_write(&out, "", 1);
    CHECK(strstr(out.p, "0,625") == NULL && strstr(out.p, "0.625") != NULL);
    setlocale(LC_NUMERIC, "C");
    m2 = model_from_text(out.p, out.n - 1, 0, ELASTORI_SOLVER_DENSE, &f2, &err);
    if (!m2) printf("    written under %s, read under C: %s\n", got, err.message);
    CHECK(m2 != NULL);
    if (m2) {
        nv = elastori_vertex_count(m1);
        CHECK_EQ_INT(elastori_vertex_count(m2), nv);
        x1 = (real *)malloc(sizeof(real) * 3 * (size_t)nv);
        x2 = (real *)malloc(sizeof(real) * 3 * (size_t)nv);
        elastori_get_positions(m1, x1);
        elastori_get_positions(m2, x2);
        for (i = 0; i < 3 * nv; ++i) if (fabs(x1[i] - x2[i]) > worst) worst = fabs(x1[i] - x2[i]);
        CHECK_LE(worst, 1e-6);
        printf("    written under %s, read under C: %d vertices, largest position difference %.2g\n", got, nv, worst);
        free(x1); free(x2);
        elastori_model_destroy(m2); elastori_fold_free(&f2);
    }
    setlocale(LC_NUMERIC, got);
    round_trip(quarter, strlen(quarter), "square base under a decimal-comma locale");
    setlocale(LC_NUMERIC, "C");
    elastori_model_destroy(m1); elastori_fold_free(&f1); free(out.p);
}

/* faces_vertices missing: the faces of the planar edge graph */
static void test_faces_rebuilt(void) {
    elastori_fold fold;
    elastori_error err;
    int f, tri = 0;
    CHECK_EQ_INT(elastori_fold_read(square_base, strlen(square_base), 0, NULL, &fold, &err), ELASTORI_OK);
    CHECK_EQ_INT(fold.faces_rebuilt, 1);
    CHECK_EQ_INT(fold.face_count, 8);
    for (f = 0; f < fold.face_count; ++f) tri += fold.face_sizes[f] == 3;
    CHECK_EQ_INT(tri, 8);
    elastori_fold_free(&fold);
    {
        /* a 3x3 grid of squares without faces: 9 quads, whatever the scale (oriedita: hundreds) */
        char buf[4096];
        int n = 0, i, j;
        n += snprintf(buf + n, sizeof buf - (size_t)n, "{\"vertices_coords\":[");
        for (j = 0; j < 4; ++j)
            for (i = 0; i < 4; ++i) n += snprintf(buf + n, sizeof buf - (size_t)n, "%s[%d,%d]", i + j ? "," : "", 250 * i, 250 * j);
        n += snprintf(buf + n, sizeof buf - (size_t)n, "],\"edges_vertices\":[");
        for (j = 0; j < 4; ++j)
            for (i = 0; i < 3; ++i) n += snprintf(buf + n, sizeof buf - (size_t)n, "%s[%d,%d]", i + j ? "," : "", 4 * j + i, 4 * j + i + 1);
        for (j = 0; j < 3; ++j)
            for (i = 0; i < 4; ++i) n += snprintf(buf + n, sizeof buf - (size_t)n, ",[%d,%d]", 4 * j + i, 4 * j + i + 4);
        n += snprintf(buf + n, sizeof buf - (size_t)n, "]}");
        CHECK_EQ_INT(elastori_fold_read(buf, (size_t)n, 0, NULL, &fold, &err), ELASTORI_OK);
        CHECK_EQ_INT(fold.face_count, 9);
        for (f = 0; f < fold.face_count; ++f) CHECK_EQ_INT(fold.face_sizes[f], 4);
        elastori_fold_free(&fold);
    }
}

static void test_frames(void) {
    const char *text = "{\"vertices_coords\":[[0,0],[1,0],[0,1]],\"faces_vertices\":[[0,1,2]],\"edges_vertices\":[[0,1],[1,2],[2,0]],"
                       "\"file_frames\":[{\"frame_inherit\":true,\"frame_parent\":0,\"vertices_coords\":[[0,0,0],[2,0,0],[0,2,0]]},"
                       "{\"vertices_coords\":[[0,0],[3,0],[0,3]],\"faces_vertices\":[[0,1,2]]}]}";
    elastori_fold f;
    elastori_error err;
    CHECK_EQ_INT(elastori_fold_read(text, strlen(text), 0, NULL, &f, &err), ELASTORI_OK);
    CHECK_EQ_INT(f.frame_count, 3);
    CHECK(f.coords[3] == 1);
    elastori_fold_free(&f);
    CHECK_EQ_INT(elastori_fold_read(text, strlen(text), 1, NULL, &f, &err), ELASTORI_OK);
    CHECK(f.coords[3] == 2);
    CHECK_EQ_INT(f.edge_count, 3); /* inherited */
    elastori_fold_free(&f);
    CHECK_EQ_INT(elastori_fold_read(text, strlen(text), 2, NULL, &f, &err), ELASTORI_OK);
    CHECK(f.coords[3] == 3);
    CHECK_EQ_INT(f.edge_count, 0); /* not inherited */
    elastori_fold_free(&f);
    CHECK_EQ_INT(elastori_fold_read(text, strlen(text), 3, NULL, &f, &err), ELASTORI_ERROR_INVALID_ARGUMENT);
    CHECK(strstr(err.message, "frame 3") != NULL);
}

static void expect_refused(const char *text, const char *needle) {
    elastori_fold f;
    elastori_error err;
    elastori_result r;
    err.message[0] = 0;
    r = elastori_fold_read(text, strlen(text), 0, NULL, &f, &err);
    CHECK(r != ELASTORI_OK);
    CHECK(f.block == NULL && f.vertex_count == 0);
    if (!strstr(err.message, needle)) { printf("    message \"%s\" lacks \"%s\"\n", err.message, needle); CHECK(0); }
}

static void test_bad_input(void) {
    char deep[600];
    int i;
    expect_refused("", "expected '{'");
    expect_refused("{\"vertices_coords\": [[0,0],[1,0],[0,1]], \"faces_vertices\": [[0,1,",
                   "faces_vertices[0][2]: unexpected end of input (expected a number)");
    expect_refused("{\"vertices_coords\": [[0,0],[1,0],[0,NaN]]}", "vertices_coords[2][1]: expected a number at line 1");
    expect_refused("{\"vertices_coords\": [[0,0],[1,0],[0,1e999]]}", "vertices_coords[2][1]: number out of range");
    expect_refused("{\"vertices_coords\": [[0,0],[1,0],[0,1.]]}", "malformed number");
    expect_refused("{\"vertices_coords\": [[0,0],[1,0],[0]]}", "vertices_coords[2]: too few entries");
    expect_refused("{\"vertices_coords\": [[0,0],[1,0],[0,1]], \"faces_vertices\": [[0,1,7]]}", "faces_vertices[0][2] = 7 is out of range");
    expect_refused("{\"vertices_coords\": [[0,0],[1,0],[0,1]], \"edges_vertices\": [[0,1],[1,-2]]}",
                   "edges_vertices[1][1]: expected a non-negative integer");
    expect_refused("{\"vertices_coords\": [[0,0],[1,0],[0,1]], \"faces_vertices\": [[0,1,2]], \"edges_vertices\": [[0,1]], "
                   "\"edges_assignment\": [\"M\",\"V\"]}",
                   "edges_assignment has 2 entries, expected 1");
    expect_refused("{\"vertices_coords\": [[0,0],[1,0],[0,1]], \"faces_vertices\": [[0,1,2]], \"edges_vertices\": [[0,1]], "
                   "\"edges_assignment\": [\"X\"]}",
                   "edges_assignment[0] = \"X\"");
    expect_refused("{\"vertices_coords\": [[0,0],[1,0],[0,1]], \"faces_vertices\": [[0,1,2]], \"edges_vertices\": [[0,1]], "
                   "\"edges_foldAngle\": [270]}",
                   "edges_foldAngle[0] = 270");
    expect_refused("{\"vertices_coords\": [[0,0],[1,0],[0,1]], \"faces_vertices\": [[0,1,2]]} trailing", "text after the top-level object");
    expect_refused("{\"faces_vertices\": [[0,1,2]]}", "vertices_coords is missing");
    /* a truncated file, trailing text (not blamed on the last field), escapes, duplicate keys */
    expect_refused("{\"vertices_coords\": [[0,0],[1,0],[0,", "unexpected end of input (expected a number)");
    expect_refused("{\"vertices_coords\": [[0,0],[1,0],[0,1]]", "unexpected end of input (expected '}')");
    expect_refused("{\"vertices_coords\": [[0,0],[1,0],[0,1]], \"faces_vertices\": [[0,1,2]]}}",
                   "fold: text after the top-level object at line 1");
    expect_refused("{\"file_creator\": \"a\\u12G4\", \"vertices_coords\": [[0,0],[1,0],[0,1]]}", "invalid \\u escape");
    expect_refused("{\"file_creator\": \"a\\q\", \"vertices_coords\": [[0,0],[1,0],[0,1]]}", "invalid escape");
    expect_refused("{\"vertices_coords\": [[0,0],[1,0],[0,1]], \"faces_vertices\": [[0,1,2]], \"vertices_coords\": [[0,0],[2,0],[0,2]]}",
                   "vertices_coords: duplicate key");
    {   /* a UTF-8 byte-order mark before the object is accepted; \u escapes that are valid too */
        const char *bom =
            "\xEF\xBB\xBF{\"file_creator\": \"\\u00e9l\", \"vertices_coords\": [[0,0],[1,0],[0,1]], \"faces_vertices\": [[0,1,2]]}";
        elastori_fold f;
        elastori_error err;
        CHECK_EQ_INT(elastori_fold_read(bom, strlen(bom), 0, NULL, &f, &err), ELASTORI_OK);
        CHECK_EQ_INT(f.vertex_count, 3);
        elastori_fold_free(&f);
    }
    for (i = 0; i < 200; ++i) deep[i] = '[';
    deep[200] = 0;
    {
        char text[700];
        snprintf(text, sizeof text, "{\"other\": %s}", deep);
        expect_refused(text, "nesting deeper than 64");
    }
    /* every prefix of a valid file is refused, none crashes */
    {
        size_t n = strlen(square_base), k;
        int ok = 0;
        for (k = 0; k < n - 1; ++k) {
            elastori_fold f;
            elastori_error err;
            char *t = (char *)malloc(k + 1);
            memcpy(t, square_base, k);
            if (elastori_fold_read(t, k, 0, NULL, &f, &err) == ELASTORI_OK) { ok++; elastori_fold_free(&f); }
            free(t);
        }
        CHECK_EQ_INT(ok, 0);
    }
    /* a cut inside the sheet: read, then refused by the model with a message */
    {
        const char *cut = "{\"vertices_coords\":[[0,0],[1,0],[1,1],[0,1]],\"faces_vertices\":[[0,1,2],[0,2,3]],"
                          "\"edges_vertices\":[[0,1],[1,2],[2,3],[3,0],[0,2]],\"edges_assignment\":[\"B\",\"B\",\"B\",\"B\",\"C\"]}";
        elastori_fold f;
        elastori_error err;
        elastori_model_desc d = {0};
        elastori_model *m = NULL;
        CHECK_EQ_INT(elastori_fold_read(cut, strlen(cut), 0, NULL, &f, &err), ELASTORI_OK);
        elastori_fold_desc(&f, 0, 1, &d);
        CHECK_EQ_INT(elastori_model_create(&d, NULL, &m, &err), ELASTORI_ERROR_INVALID_MESH);
        CHECK(strstr(err.message, "edge 0-2 (override 4) is marked boundary (in FOLD: a cut, C)") != NULL);
        elastori_fold_free(&f);
    }
}

/* Folding to the targets: a Miura-ori from flat, the square base; every intermediate state
   in equilibrium (elastori_actuate only advances on a converged step). */
static void test_actuation(void) {
    scene folded, flat;
    elastori_scene_params p = scene_params(ELASTORI_SCENE_MIURA, 4, 4);
    real *targets, *ang, reached;
    elastori_info info;
    int e, ne;
    double worst = 0;
    p.tilt_deg = 45;
    scene_make(&folded, &p, NULL, NULL);
    ne = elastori_edge_count(folded.m);
    targets = (real *)malloc(sizeof(real) * (size_t)ne); ang = (real *)malloc(sizeof(real) * (size_t)ne);
    elastori_get_fold_angles(folded.m, targets);
    p.flat = 1;
    scene_make(&flat, &p, NULL, NULL);
    for (e = 0; e < ne; ++e) {
        elastori_edge_kind k = ELASTORI_EDGE_DEFAULT;
        elastori_edge_info(flat.m, e, NULL, NULL, &k, NULL, NULL);
        if (k == ELASTORI_EDGE_CREASE) elastori_set_stiffness(flat.m, e, 1);
    }
    CHECK_EQ_INT(elastori_actuate(flat.m, targets, NULL, 0, 100, 0, NULL, &reached, &info), ELASTORI_OK);
    CHECK_NEAR(reached, 100, 0);
    CHECK_EQ_INT(info.status, ELASTORI_STATUS_CONVERGED);
    elastori_get_fold_angles(flat.m, ang);
    for (e = 0; e < ne; ++e) if (fabs(ang[e] - targets[e]) > worst) worst = fabs(ang[e] - targets[e]);
    printf("    Miura 4x4 (tilt 45) from flat to 100%%: worst angle error %.1e degrees\n", worst);
    CHECK_LE(worst, 0.1);
    CHECK_LE(info.equilibrium_residual, 1e-10);
    free(targets); free(ang);
    scene_free(&folded); scene_free(&flat);
    {
        elastori_fold f;
        elastori_error err;
        elastori_model *m = model_from_text(square_base, strlen(square_base), 0, ELASTORI_SOLVER_DENSE, &f, &err);
        real t[64], a[64];
        unsigned char has[64];
        double w = 0;
        CHECK(m != NULL);
        if (!m) return;
        ne = elastori_edge_count(m);
        elastori_fold_targets(m, &f, t, has);
        CHECK_EQ_INT(elastori_actuate(m, t, has, 0, 100, 0, NULL, &reached, &info), ELASTORI_OK);
        elastori_get_fold_angles(m, a);
        for (e = 0; e < ne; ++e) if (has[e] && fabs(a[e] - t[e]) > w) w = fabs(a[e] - t[e]);
        printf("    square base to 100%%: reached %.0f%%, worst angle error %.1e degrees\n", reached, w);
        CHECK_NEAR(reached, 100, 0);
        CHECK_LE(w, 0.1);
        elastori_model_destroy(m);
        elastori_fold_free(&f);
    }
}

/* Folds m from flat to percent of the targets: reached, CONVERGED, lengths within TOL and
   equilibrium within eq_tol. */
static void check_folds_to(elastori_model *m, const real *targets, const unsigned char *has, double percent, double eq_tol,
                           elastori_info *info) {
    real reached = -1;
    CHECK_EQ_INT(elastori_actuate(m, targets, has, 0, (real)percent, 0, NULL, &reached, info), ELASTORI_OK);
    CHECK_NEAR(reached, percent, 0);
    CHECK_EQ_INT(info->status, ELASTORI_STATUS_CONVERGED);
    CHECK_LE(info->length_residual, TOL);
    CHECK_LE(info->equilibrium_residual, eq_tol);
}

/* Folding from the exact flat sheet, where C is rank deficient and Newton on the equations
   stalls: a Miura-ori 4x4 and a waterbomb base generated here (a degree-8 vertex: diagonals
   valleys, midlines mountains). At each asked percent the state is an equilibrium to the
   tolerance, every crease folds to its target's side, and the state is stable (0 directions
   of negative curvature; dense back-end). */
static void check_fold_from_flat(elastori_model *m, const real *targets, const unsigned char *has, double percent, const char *name) {
    elastori_info info;
    real *ang = (real *)malloc(sizeof(real) * (size_t)elastori_edge_count(m));
    int e, wrong = 0, driven = 0, neg = -2;
    check_folds_to(m, targets, has, percent, TOL, &info);
    elastori_get_fold_angles(m, ang);
    for (e = 0; e < elastori_edge_count(m); ++e) {
        if ((has && !has[e]) || fabs(targets[e]) < 1e-6) continue; /* (a flat panel's diagonal) */
        driven++;
        if (targets[e] * ang[e] <= 0) wrong++;
    }
    CHECK(driven > 0);
    CHECK_EQ_INT(wrong, 0);
    CHECK_EQ_INT(info.negative_curvature, 0);
    CHECK_EQ_INT(elastori_stability(m, NULL, &neg), ELASTORI_OK);
    CHECK_EQ_INT(neg, 0);
    printf("    %s from flat to %.0f%%: %d creases on their side, equilibrium %.1e, lengths %.1e, %d negative directions\n", name,
           percent, driven - wrong, (double)info.equilibrium_residual, (double)info.length_residual, info.negative_curvature);
    free(ang);
}

static void test_fold_from_flat(void) {
    static const real wx[27] = {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0, -1, 1, 0, -1, 0, 0, -1, -1, 0, 0, -1, 0, 1, -1, 0};
    static const int wt[24] = {0, 1, 2, 0, 2, 3, 0, 3, 4, 0, 4, 5, 0, 5, 6, 0, 6, 7, 0, 7, 8, 0, 8, 1};
    double percents[2] = {50, 100};
    int k;
    for (k = 0; k < 2; ++k) { /* Miura 4x4, tilt 45: targets its rigid angles; creases k = 1 */
        scene folded, flat;
        elastori_scene_params p = scene_params(ELASTORI_SCENE_MIURA, 4, 4);
        real *targets;
        int e;
        p.tilt_deg = 45;
        scene_make(&folded, &p, NULL, NULL);
        targets = (real *)malloc(sizeof(real) * (size_t)elastori_edge_count(folded.m));
        elastori_get_fold_angles(folded.m, targets);
        p.flat = 1;
        scene_make(&flat, &p, NULL, NULL);
        for (e = 0; e < elastori_edge_count(flat.m); ++e) {
            elastori_edge_kind kind = ELASTORI_EDGE_DEFAULT;
            elastori_edge_info(flat.m, e, NULL, NULL, &kind, NULL, NULL);
            if (kind == ELASTORI_EDGE_CREASE) elastori_set_stiffness(flat.m, e, 1);
        }
        check_fold_from_flat(flat.m, targets, NULL, percents[k], "Miura 4x4");
        free(targets);
        scene_free(&folded); scene_free(&flat);
    }
    for (k = 0; k < 2; ++k) { /* waterbomb base: centre 0, boundary 1..8 counter-clockwise from (1, 0) */
        elastori_model_desc d;
        elastori_model *m = NULL;
        elastori_error err;
        real targets[16];
        int e;
        memset(&d, 0, sizeof d);
        d.vertex_count = 9; d.dim = 3; d.coords = wx; d.face_count = 8; d.face_vertices = wt; d.crease_stiffness = 1;
        d.solver = ELASTORI_SOLVER_DENSE;
        CHECK_EQ_INT(elastori_model_create(&d, NULL, &m, &err), ELASTORI_OK);
        if (!m) return;
        for (e = 0; e < elastori_edge_count(m); ++e) {
            int u, v, other;
            elastori_edge_info(m, e, &u, &v, NULL, NULL, NULL);
            other = u == 0 ? v : v == 0 ? u : -1;
            /* corners (even boundary vertices) on the diagonals: valleys; midpoints: mountains */
            targets[e] = other < 0 ? 0 : (other % 2 == 0 ? 120 : -120);
        }
        check_fold_from_flat(m, targets, NULL, percents[k], "waterbomb base");
        elastori_model_destroy(m);
    }
}

/* A hyperbolic paraboloid built here: a centre vertex and 7 concentric squares (corners only, 29
   vertices), the squares' sides alternately valleys and mountains (targets +-90 degrees at 100 %),
   the radial lines through the corners and one diagonal of each trapezoid between squares as
   panel bends (target 0). It is not rigidly foldable: its creases fold only as far as bending
   the panels pays. From the exact flat sheet (the second-order start) to 25, 50 and 100 %: an
   equilibrium to the tolerance, every crease on its target's side, stable on the dense
   back-end, the sparse back-end on the same path (fold angles within 1e-6 degrees), and energy
   below the flat sheet's at the same rest angles. */
#define HYPAR_RINGS_MAX 7
static elastori_model *hypar_rings(elastori_solver solver, int rings, int flat_start, real *targets) {
    static real x[(1 + 4 * HYPAR_RINGS_MAX) * 3];
    static int tri[8 * HYPAR_RINGS_MAX * 3], ev[2 * 4 * HYPAR_RINGS_MAX], keep[4 * HYPAR_RINGS_MAX];
    static elastori_edge_kind kinds[4 * HYPAR_RINGS_MAX];
    elastori_model_desc d;
    elastori_model *m = NULL;
    elastori_error err;
    int r, c, t = 0, ne, e, side = 0;
    if (rings > HYPAR_RINGS_MAX) return NULL;
    x[0] = x[1] = x[2] = 0;
    for (r = 1; r <= rings; ++r)
        for (c = 0; c < 4; ++c) { /* corner c of square r: (+-r, +-r), counter-clockwise from (r, r) */
            int v = 1 + 4 * (r - 1) + c;
            x[3 * v] = (real)(c == 0 || c == 3 ? r : -r);
            x[3 * v + 1] = (real)(c < 2 ? r : -r);
            x[3 * v + 2] = 0;
        }
    for (c = 0; c < 4; ++c) { tri[t++] = 0; tri[t++] = 1 + c; tri[t++] = 1 + (c + 1) % 4; }
    for (r = 1; r < rings; ++r)
        for (c = 0; c < 4; ++c) { /* trapezoid a b (inner) B A (outer), split along a-B */
            int a = 1 + 4 * (r - 1) + c, b = 1 + 4 * (r - 1) + (c + 1) % 4, A = a + 4, B = b + 4;
            tri[t++] = a; tri[t++] = A; tri[t++] = B;
            tri[t++] = a; tri[t++] = B; tri[t++] = b;
        }
    for (r = 1; r < rings; ++r) /* the squares' sides are creases; every other interior edge bends */
        for (c = 0; c < 4; ++c) {
            ev[2 * side] = 1 + 4 * (r - 1) + c; ev[2 * side + 1] = 1 + 4 * (r - 1) + (c + 1) % 4;
            kinds[side] = ELASTORI_EDGE_CREASE; keep[side] = r; side++;
        }
    memset(&d, 0, sizeof d);
    d.vertex_count = 1 + 4 * rings; d.dim = 3; d.coords = x; d.face_count = t / 3; d.face_vertices = tri;
    d.crease_stiffness = 1; d.bending_stiffness = 1; d.diagonal_kind = ELASTORI_EDGE_BENDING; d.solver = solver;
    d.edge_count = side; d.edge_vertices = ev; d.edge_kinds = kinds; d.flat_start = flat_start;
    CHECK_EQ_INT(elastori_model_create(&d, NULL, &m, &err), ELASTORI_OK);
    if (!m) return NULL;
    ne = elastori_edge_count(m);
    for (e = 0; e < ne; ++e) {
        int u, v, k;
        targets[e] = 0;
        elastori_edge_info(m, e, &u, &v, NULL, NULL, NULL);
        for (k = 0; k < side; ++k)
            if ((ev[2 * k] == u && ev[2 * k + 1] == v) || (ev[2 * k] == v && ev[2 * k + 1] == u)) targets[e] = keep[k] % 2 ? 90 : -90;
    }
    return m;
}
static elastori_model *hypar_model(elastori_solver solver, real *targets) { return hypar_rings(solver, 7, 0, targets); }

/* Drags on the flat hypar (no rest angle: the flat sheet is an equilibrium, and a bifurcation
   point): a corner pulled out of the plane over 8 frames, each frame converged, on both
   back-ends, and the corner off the plane at the end. */
static void test_hypar_flat_drag(void) {
    int k;
    for (k = 0; k < 2; ++k) {
        real targets[128], x[29 * 3], goal[3];
        elastori_model *m = hypar_model(k ? ELASTORI_SOLVER_SPARSE : ELASTORI_SOLVER_DENSE, targets);
        elastori_info info;
        int f, converged = 0, e, v = 28; /* a corner of the outer square */
        if (!m) return;
        for (e = 0; e < elastori_edge_count(m); ++e) elastori_set_stiffness(m, e, 1);
        elastori_set_support(m, 0, 1); elastori_set_support(m, 1, 1); elastori_set_support(m, 3, 1);
        elastori_get_positions(m, x);
        goal[0] = x[3 * v]; goal[1] = x[3 * v + 1]; goal[2] = 2;
        CHECK_EQ_INT(elastori_set_drag(m, v, goal), ELASTORI_OK);
        for (f = 0; f < 8; ++f) {
            CHECK_EQ_INT(elastori_step(m, NULL, &info), ELASTORI_OK);
            converged += info.status == ELASTORI_STATUS_CONVERGED;
        }
        elastori_get_positions(m, x);
        printf("    flat hypar, corner dragged out of plane (%s): %d of 8 frames converged, corner at height %.3g, equilibrium %.1e\n",
               k ? "sparse" : "dense", converged, (double)x[3 * v + 2], (double)info.equilibrium_residual);
        CHECK_EQ_INT(converged, 8);
        CHECK(fabs((double)x[3 * v + 2]) > 0.1);
        elastori_model_destroy(m);
    }
}

static void test_hypar_from_flat(void) {
    static const double percents[3] = {25, 50, 100};
    real targets[128], ad[128], as[128];
    int k;
    for (k = 0; k < 3; ++k) {
        elastori_model *md = hypar_model(ELASTORI_SOLVER_DENSE, targets), *ms = hypar_model(ELASTORI_SOLVER_SPARSE, targets);
        elastori_info info;
        real reached = -1;
        double worst = 0, flat_energy = 0;
        int e, ne, wrong = 0, creases = 0, neg = -2;
        CHECK(md && ms);
        if (!md || !ms) return;
        ne = elastori_edge_count(md);
        for (e = 0; e < ne; ++e) elastori_set_rest_angle(md, e, targets[e] * (real)percents[k] / 100);
        flat_energy = elastori_bending_energy(md); /* the flat sheet at the final rest angles */
        CHECK_EQ_INT(elastori_actuate(md, targets, NULL, 0, (real)percents[k], 0, NULL, &reached, &info), ELASTORI_OK);
        CHECK_NEAR(reached, percents[k], 0);
        CHECK_EQ_INT(info.status, ELASTORI_STATUS_CONVERGED);
        CHECK_LE(info.equilibrium_residual, TOL);
        CHECK_LE(info.length_residual, TOL);
        CHECK_EQ_INT(elastori_stability(md, NULL, &neg), ELASTORI_OK);
        CHECK_EQ_INT(neg, 0);
        elastori_get_fold_angles(md, ad);
        for (e = 0; e < ne; ++e) {
            if (targets[e] == 0) continue;
            creases++;
            if (targets[e] * ad[e] <= 0) wrong++;
        }
        CHECK_EQ_INT(creases, 24);
        CHECK_EQ_INT(wrong, 0);
        CHECK(elastori_bending_energy(md) < flat_energy);
        CHECK_EQ_INT(elastori_actuate(ms, targets, NULL, 0, (real)percents[k], 0, NULL, &reached, &info), ELASTORI_OK);
        CHECK_NEAR(reached, percents[k], 0);
        CHECK_EQ_INT(info.status, ELASTORI_STATUS_CONVERGED);
        elastori_get_fold_angles(ms, as);
        for (e = 0; e < ne; ++e) if (fabs((double)(as[e] - ad[e])) > worst) worst = fabs((double)(as[e] - ad[e]));
        CHECK_LE(worst, sizeof(real) == 4 ? 1e-1 : 1e-6);
        printf("    hypar (29 vertices) from flat to %.0f%%: %d creases on their side, energy %.4g (flat %.4g), equilibrium %.1e, "
               "stable, sparse within %.1e degrees\n", percents[k], creases - wrong, (double)elastori_bending_energy(md), flat_energy,
               (double)info.equilibrium_residual, worst);
        elastori_model_destroy(md);
        elastori_model_destroy(ms);
    }
}

/* The equilibrated Newton (the continuation's fallback where Newton on the raw C converges only
   linearly: ethsim_hyparsix), on the sparse back-end (Ruiz's scaling applied to C in the KKT
   matrix, the step by refinement) against the dense one (pivoted QR of the scaled dense C):
   the hypar folded to 20 % on the sparse back-end, its state given to both with the rest angles
   of 25 %. Both converge to an equilibrium within the tolerance, on the same state (fold angles
   within 1e-6 degrees; float 1e-1), in Newton iterations within one of each other (the same
   scaled steps, each converging quadratically). */
static void test_equilibrated_newton_back_ends_agree(void) {
    real targets[128], ad[128], as[128], reached = -1, *z;
    elastori_model *md = hypar_model(ELASTORI_SOLVER_DENSE, targets), *ms = hypar_model(ELASTORI_SOLVER_SPARSE, targets);
    elastori_settings s = elastori__settings(NULL);
    elastori_info id, is;
    elastori_status std, sts;
    double worst = 0;
    int e, ne;
    CHECK(md && ms);
    if (!md || !ms) return;
    ne = elastori_edge_count(md);
    CHECK_EQ_INT(elastori_actuate(ms, targets, NULL, 0, 20, 0, NULL, &reached, &is), ELASTORI_OK);
    CHECK_NEAR(reached, 20, 0);
    z = (real *)malloc(sizeof(real) * (size_t)elastori_unknown_count(ms));
    elastori_get_z(ms, z);
    CHECK_EQ_INT(elastori_set_z(md, z), ELASTORI_OK);
    for (e = 0; e < ne; ++e) {
        elastori_set_rest_angle(md, e, targets[e] * (real)0.25);
        elastori_set_rest_angle(ms, e, targets[e] * (real)0.25);
    }
    elastori__apply_scale(md, s.force_density_scale);
    elastori__apply_scale(ms, s.force_density_scale);
    memset(&id, 0, sizeof id);
    memset(&is, 0, sizeof is);
    std = elastori__try_equilibrated(md, &s, &id);
    sts = elastori__try_equilibrated(ms, &s, &is);
    CHECK_EQ_INT(std, ELASTORI_STATUS_CONVERGED);
    CHECK_EQ_INT(sts, ELASTORI_STATUS_CONVERGED);
    CHECK_LE(is.equilibrium_residual, TOL);
    CHECK_LE(is.length_residual, TOL);
    CHECK_LE(abs(is.newton_iterations - id.newton_iterations), 1);
    elastori_get_fold_angles(md, ad);
    elastori_get_fold_angles(ms, as);
    for (e = 0; e < ne; ++e) if (fabs((double)(as[e] - ad[e])) > worst) worst = fabs((double)(as[e] - ad[e]));
    CHECK_LE(worst, sizeof(real) == 4 ? 1e-1 : 1e-6);
    printf("    hypar 20 -> 25 %%: dense %d Newton iterations, sparse %d (%d refinement steps), equilibrium %.1e, angles within %.1e "
           "degrees\n", id.newton_iterations, is.newton_iterations, is.refinements, (double)is.equilibrium_residual, worst);
    free(z);
    elastori_model_destroy(md);
    elastori_model_destroy(ms);
}

/* The sparse back-end's folding solver (the energy's Cholesky on the vertex graph, reserved for
   flat sheets) against the minimum-norm KKT path it replaces there (flat_start -1 reserves
   neither it nor the dense start): a flat Miura-ori 12x12 (169 vertices: above the dense
   start's size; creases k = 1, targets its rigid angles at tilt 45) folded to 25 % and 50 %,
   both CONVERGED to an equilibrium within the tolerance on the same state (fold angles within
   1e-6 degrees), every crease on its side, and stable (a dense twin set to the state counts). */
typedef struct fold_desc_edit { elastori_solver solver; int flat_start; } fold_desc_edit;
static void edit_fold_desc(elastori_model_desc *d, void *ctx) {
    const fold_desc_edit *e = (const fold_desc_edit *)ctx;
    d->solver = e->solver;
    d->flat_start = e->flat_start;
    d->crease_stiffness = 1; /* (the sparse pattern holds the hinges that have a stiffness at creation) */
}
/* to's rest angles from's (creases' times sign) */
static void set_rests_like(elastori_model *to, const elastori_model *from, real sign) {
    int e;
    for (e = 0; e < elastori_edge_count(from); ++e) {
        elastori_edge_kind kind = ELASTORI_EDGE_DEFAULT;
        real rest = 0;
        elastori_edge_info(from, e, NULL, NULL, &kind, NULL, &rest);
        if (kind != ELASTORI_EDGE_BOUNDARY) elastori_set_rest_angle(to, e, kind == ELASTORI_EDGE_CREASE ? sign * rest : rest);
    }
}
static void test_sparse_fold_solvers_agree(void) {
    static const double percents[2] = {25, 50};
    static const fold_desc_edit with_cholesky = {ELASTORI_SOLVER_SPARSE, 0}, with_kkt = {ELASTORI_SOLVER_SPARSE, -1},
                                dense = {ELASTORI_SOLVER_DENSE, -1};
    int k;
    for (k = 0; k < 2; ++k) {
        scene folded, sc, sk, sd;
        elastori_scene_params p = scene_params(ELASTORI_SCENE_MIURA, 12, 12);
        elastori_info ic, ik;
        real reached = -1, *targets, *ac, *ak, *x;
        double worst = 0;
        int e, ne, wrong = 0, creases = 0, neg = -2;
        p.tilt_deg = 45;
        scene_make(&folded, &p, NULL, NULL);
        ne = elastori_edge_count(folded.m);
        targets = (real *)malloc(sizeof(real) * (size_t)ne); ac = (real *)malloc(sizeof(real) * (size_t)ne);
        ak = (real *)malloc(sizeof(real) * (size_t)ne);
        elastori_get_fold_angles(folded.m, targets);
        p.flat = 1;
        scene_make(&sc, &p, edit_fold_desc, (void *)&with_cholesky);
        scene_make(&sk, &p, edit_fold_desc, (void *)&with_kkt);
        scene_make(&sd, &p, edit_fold_desc, (void *)&dense);
        CHECK(sc.m->vc.S != NULL && sc.m->fs == NULL);
        CHECK(sk.m->vc.S == NULL && sk.m->fs == NULL);
        CHECK_EQ_INT(elastori_actuate(sc.m, targets, NULL, 0, (real)percents[k], 0, NULL, &reached, &ic), ELASTORI_OK);
        CHECK_NEAR(reached, percents[k], 0);
        CHECK_EQ_INT(ic.status, ELASTORI_STATUS_CONVERGED);
        CHECK_LE(ic.equilibrium_residual, TOL);
        CHECK_LE(ic.length_residual, TOL);
        CHECK_EQ_INT(elastori_actuate(sk.m, targets, NULL, 0, (real)percents[k], 0, NULL, &reached, &ik), ELASTORI_OK);
        CHECK_NEAR(reached, percents[k], 0);
        CHECK_EQ_INT(ik.status, ELASTORI_STATUS_CONVERGED);
        elastori_get_fold_angles(sc.m, ac);
        elastori_get_fold_angles(sk.m, ak);
        for (e = 0; e < ne; ++e) {
            elastori_edge_kind kind = ELASTORI_EDGE_DEFAULT;
            if (fabs((double)(ac[e] - ak[e])) > worst) worst = fabs((double)(ac[e] - ak[e]));
            elastori_edge_info(sc.m, e, NULL, NULL, &kind, NULL, NULL);
            if (kind != ELASTORI_EDGE_CREASE || fabs((double)targets[e]) < 1e-6) continue;
            creases++;
            if (targets[e] * ac[e] <= 0) wrong++;
        }
        CHECK(creases > 200);
        CHECK_EQ_INT(wrong, 0);
        CHECK_LE(worst, sizeof(real) == 4 ? 1e-1 : 1e-6);
        x = (real *)malloc(sizeof(real) * (size_t)elastori_unknown_count(sc.m));
        elastori_get_z(sc.m, x); /* positions and force densities: the Hessian's w terms */
        CHECK_EQ_INT(elastori_set_z(sd.m, x), ELASTORI_OK);
        set_rests_like(sd.m, sc.m, 1);
        CHECK_EQ_INT(elastori_stability(sd.m, NULL, &neg), ELASTORI_OK);
        CHECK_EQ_INT(neg, 0);
        printf("    flat Miura 12x12 to %.0f%%: Cholesky path %d Newton / %d factorizations, KKT path %d / %d; angles within %.1e "
               "degrees, %d creases on their side, stable\n", percents[k], ic.newton_iterations, ic.factorizations, ik.newton_iterations,
               ik.factorizations, worst, creases - wrong);
        free(targets); free(ac); free(ak); free(x);
        scene_free(&folded); scene_free(&sc); scene_free(&sk); scene_free(&sd);
    }
}

/* The sparse back-end's stability count (the inertia of the energy's S, factored with signs)
   against the dense one (Bunch-Kaufman on H + kappa J^T J): on a flat Miura 12x12 folded to
   50 % (a free sheet: its rigid motions held by six coordinates), and with every crease's rest
   angle reversed and a corner triangle anchored, a state whose energy curves down along the
   Miura's mechanism (not an equilibrium; the count is the second variation's on the constraint
   set all the same). */
static void test_sparse_stability_count(void) {
    static const fold_desc_edit with_cholesky = {ELASTORI_SOLVER_SPARSE, 0}, dense = {ELASTORI_SOLVER_DENSE, -1};
    scene folded, sc, sd;
    elastori_scene_params p = scene_params(ELASTORI_SCENE_MIURA, 12, 12);
    elastori_info info;
    real reached = -1, *targets, *z, *x;
    int k, ns = -2, nd = -2, corner[3];
    p.tilt_deg = 45;
    scene_make(&folded, &p, NULL, NULL);
    targets = (real *)malloc(sizeof(real) * (size_t)elastori_edge_count(folded.m));
    elastori_get_fold_angles(folded.m, targets);
    p.flat = 1;
    scene_make(&sc, &p, edit_fold_desc, (void *)&with_cholesky);
    scene_make(&sd, &p, edit_fold_desc, (void *)&dense);
    CHECK_EQ_INT(elastori_actuate(sc.m, targets, NULL, 0, 50, 0, NULL, &reached, &info), ELASTORI_OK);
    CHECK_EQ_INT(info.status, ELASTORI_STATUS_CONVERGED);
    z = (real *)malloc(sizeof(real) * (size_t)elastori_unknown_count(sc.m));
    x = (real *)malloc(sizeof(real) * 3 * (size_t)elastori_vertex_count(sc.m));
    elastori_get_z(sc.m, z);
    CHECK_EQ_INT(elastori_set_z(sd.m, z), ELASTORI_OK);
    set_rests_like(sd.m, sc.m, 1);
    CHECK_EQ_INT(elastori_stability(sd.m, NULL, &nd), ELASTORI_OK);
    CHECK_EQ_INT(elastori_stability(sc.m, NULL, &ns), ELASTORI_OK);
    CHECK_EQ_INT(info.negative_curvature, nd); /* the fold's own count, from the sparse factor */
    CHECK_EQ_INT(ns, nd);
    CHECK_EQ_INT(nd, 0);
    printf("    Miura 12x12 folded to 50%%: %d directions of negative curvature, sparse and dense\n", ns);
    set_rests_like(sc.m, sc.m, -1);
    set_rests_like(sd.m, sc.m, 1);
    elastori_get_positions(sc.m, x);
    memcpy(corner, elastori_triangles(sc.m), sizeof corner);
    for (k = 0; k < 3; ++k) {
        CHECK_EQ_INT(elastori_set_support(sc.m, corner[k], 1), ELASTORI_OK);
        CHECK_EQ_INT(elastori_set_anchor(sc.m, corner[k], x + 3 * corner[k]), ELASTORI_OK);
        CHECK_EQ_INT(elastori_set_support(sd.m, corner[k], 1), ELASTORI_OK);
        CHECK_EQ_INT(elastori_set_anchor(sd.m, corner[k], x + 3 * corner[k]), ELASTORI_OK);
    }
    ns = nd = -2;
    CHECK_EQ_INT(elastori_stability(sd.m, NULL, &nd), ELASTORI_OK);
    CHECK_EQ_INT(elastori_stability(sc.m, NULL, &ns), ELASTORI_OK);
    CHECK_EQ_INT(ns, nd);
    CHECK(nd >= 1);
    printf("    the same state, rest angles reversed, a corner anchored: %d directions, sparse and dense\n", ns);
    { /* where the back-end cannot tell: a sparse model without the energy's factor says -1; the matrix-free one refuses */
        static const fold_desc_edit kkt_only = {ELASTORI_SOLVER_SPARSE, -1}, krylov = {ELASTORI_SOLVER_CG, -1};
        scene sk, sg;
        scene_make(&sk, &p, edit_fold_desc, (void *)&kkt_only);
        scene_make(&sg, &p, edit_fold_desc, (void *)&krylov);
        CHECK(sk.m->vc.S == NULL);
        CHECK_EQ_INT(elastori_set_z(sk.m, z), ELASTORI_OK);
        set_rests_like(sk.m, sc.m, 1);
        ns = -2;
        CHECK_EQ_INT(elastori_stability(sk.m, NULL, &ns), ELASTORI_OK);
        CHECK_EQ_INT(ns, -1);
        CHECK_EQ_INT(elastori_set_z(sg.m, z), ELASTORI_OK);
        CHECK_EQ_INT(elastori_stability(sg.m, NULL, &ns), ELASTORI_ERROR_INVALID_ARGUMENT);
        CHECK(strstr(elastori_model_error(sg.m), "matrix-free") != NULL);
        scene_free(&sk); scene_free(&sg);
    }
    free(targets); free(z); free(x);
    scene_free(&folded); scene_free(&sc); scene_free(&sd);
}

/* The second-order start in its two forms: dense (the self-stress basis N from a pivoted QR,
   y alone as unknowns) and sparse ((u, y) per vertex, the E length rows as constraints, the
   vertex-graph Cholesky), on the 29-vertex hypar from flat to 25, 50 and 100 %: the same
   equilibrium up to the pattern's symmetry (the quarter turn maps the crease pattern onto
   itself and a saddle onto its mirror, equally low: which of the two a start picks is
   rounding's choice), so the same fold angles as a set (sorted, within 1e-6 degrees) and the
   same bending energy (1e-9 relative); every crease on its side. The sparse model is made to
   take the sparse form by dropping its dense scratch (an internal field). */
static int compare_reals(const void *a, const void *b) {
    real x = *(const real *)a, y = *(const real *)b;
    return x < y ? -1 : x > y;
}
static void test_sparse_second_order_start(void) {
    static const double percents[3] = {25, 50, 100};
    real targets[128], ad[128], as[128];
    int k;
    for (k = 0; k < 3; ++k) {
        elastori_model *md = hypar_model(ELASTORI_SOLVER_DENSE, targets), *ms = hypar_model(ELASTORI_SOLVER_SPARSE, targets);
        elastori_info id, is;
        real reached = -1;
        double worst = 0, energy_d, energy_s;
        int e, ne, wrong = 0;
        CHECK(md && ms);
        if (!md || !ms) return;
        CHECK(ms->fs != NULL && ms->vc.S != NULL);
        ms->fs = NULL;
        ne = elastori_edge_count(md);
        CHECK_EQ_INT(elastori_actuate(md, targets, NULL, 0, (real)percents[k], 0, NULL, &reached, &id), ELASTORI_OK);
        CHECK_NEAR(reached, percents[k], 0);
        CHECK_EQ_INT(elastori_actuate(ms, targets, NULL, 0, (real)percents[k], 0, NULL, &reached, &is), ELASTORI_OK);
        CHECK_NEAR(reached, percents[k], 0);
        CHECK_EQ_INT(is.status, ELASTORI_STATUS_CONVERGED);
        CHECK_LE(is.equilibrium_residual, TOL);
        CHECK_LE(is.length_residual, TOL);
        elastori_get_fold_angles(md, ad);
        elastori_get_fold_angles(ms, as);
        for (e = 0; e < ne; ++e) if (targets[e] != 0 && targets[e] * as[e] <= 0) wrong++;
        qsort(ad, (size_t)ne, sizeof(real), compare_reals);
        qsort(as, (size_t)ne, sizeof(real), compare_reals);
        for (e = 0; e < ne; ++e) if (fabs((double)(as[e] - ad[e])) > worst) worst = fabs((double)(as[e] - ad[e]));
        energy_d = (double)elastori_bending_energy(md);
        energy_s = (double)elastori_bending_energy(ms);
        CHECK_EQ_INT(wrong, 0);
        CHECK_LE(worst, sizeof(real) == 4 ? 1e-1 : 1e-6);
        CHECK_LE(fabs(energy_s - energy_d), (sizeof(real) == 4 ? 1e-3 : 1e-9) * energy_d);
        printf("    hypar to %.0f%%: sparse start %d Newton / %d factorizations, dense start %d / %d; sorted angles within %.1e degrees, "
               "energies %.9g / %.9g\n",
               percents[k], is.newton_iterations, is.factorizations, id.newton_iterations, id.factorizations, worst, energy_s, energy_d);
        elastori_model_destroy(md);
        elastori_model_destroy(ms);
    }
}

/* ../shared/fold's flat hypar (slivers in its outer ring: the equilibrium residual's rounding
   floor is above 1e-12 there) and waterbomb, folded from flat to 100 % as the CLI does (sparse
   back-end, creases k = 1): every crease on its side, an equilibrium (lengths to the tolerance,
   forces to the tolerance or their floor: CONVERGED), and stable (a dense twin counts). */
static void test_shared_flat_folds(void) {
    const char *files[2] = {"ethsim_hypar", "ethsim_waterbomb"};
    int i;
    for (i = 0; i < 2; ++i) {
        elastori_fold f, f2;
        elastori_model *m, *md;
        elastori_info info;
        real *tg = NULL, *tg2 = NULL, *ang;
        unsigned char *has = NULL, *has2 = NULL;
        int e, ne, wrong = 0, driven = 0, neg = -2, absent;
        m = shared_model(files[i], ELASTORI_SOLVER_SPARSE, &f, &tg, &has, &absent);
        if (absent) { SKIP("../shared/fold is absent"); }
        md = shared_model(files[i], ELASTORI_SOLVER_DENSE, &f2, &tg2, &has2, &absent);
        CHECK(m != NULL && md != NULL);
        if (!m || !md) continue;
        ne = elastori_edge_count(m);
        ang = (real *)malloc(sizeof(real) * (size_t)ne);
        check_folds_to(m, tg, has, 100, sizeof(real) == 4 ? 1e-3 : 1e-10, &info);
        elastori_get_fold_angles(m, ang);
        for (e = 0; e < ne; ++e) {
            if (!has[e] || fabs((double)tg[e]) < 1e-6) continue;
            driven++;
            if (tg[e] * ang[e] <= 0) wrong++;
        }
        CHECK(driven > 0);
        CHECK_EQ_INT(wrong, 0);
        {
            real *z = (real *)malloc(sizeof(real) * (size_t)elastori_unknown_count(m));
            elastori_get_z(m, z);
            CHECK_EQ_INT(elastori_set_z(md, z), ELASTORI_OK);
            for (e = 0; e < ne; ++e) {
                real rest = 0;
                elastori_edge_info(m, e, NULL, NULL, NULL, NULL, &rest);
                elastori_set_rest_angle(md, e, rest);
            }
            CHECK_EQ_INT(elastori_stability(md, NULL, &neg), ELASTORI_OK);
            CHECK_EQ_INT(neg, 0);
            free(z);
        }
        printf("    %s from flat to 100%%: %d creases on their side, equilibrium %.1e, lengths %.1e, %d negative directions\n", files[i],
               driven - wrong, (double)info.equilibrium_residual, (double)info.length_residual, neg);
        free(tg); free(ang); free(has); free(tg2); free(has2);
        elastori_model_destroy(m); elastori_model_destroy(md);
        elastori_fold_free(&f); elastori_fold_free(&f2);
    }
}

/* Rigid loop closure of targets: the fold angles of a rigid folded Miura close at every interior
   vertex (to rounding) and at 0 percent; a single crease moved by 2 degrees opens the loops at
   its interior ends only; files from ../shared/fold whose targets are a rigid state close, one
   whose targets are not (measured in the second round with a separate script) does not. */
static void test_target_closure(void) {
    scene folded;
    elastori_scene_params p = scene_params(ELASTORI_SCENE_MIURA, 4, 4);
    real *targets;
    elastori_closure c;
    int ne, e, u, v, interior_ends;
    p.tilt_deg = 45;
    scene_make(&folded, &p, NULL, NULL);
    ne = elastori_edge_count(folded.m);
    targets = (real *)malloc(sizeof(real) * (size_t)ne);
    elastori_get_fold_angles(folded.m, targets);
    CHECK_EQ_INT(elastori_check_target_closure(folded.m, targets, NULL, 100, 0, &c), ELASTORI_OK);
    printf("    Miura 4x4 (tilt 45), its own fold angles: %d interior vertices checked, %d open, worst %.1e\n", c.checked, c.open,
           (double)c.worst_error);
    CHECK_EQ_INT(c.checked, 9);
    CHECK_EQ_INT(c.open, 0);
    CHECK_LE(c.worst_error, sizeof(real) == 4 ? 1e-5 : 1e-12);
    CHECK_EQ_INT(elastori_check_target_closure(folded.m, targets, NULL, 0, 0, &c), ELASTORI_OK);
    CHECK_LE(c.worst_error, sizeof(real) == 4 ? 1e-5 : 1e-12); /* flat closes: the sectors sum to 360 degrees */
    /* an interior crease (both ends interior) moved by 2 degrees */
    for (e = 0; e < ne; ++e) {
        elastori_edge_kind k;
        elastori_edge_info(folded.m, e, &u, &v, &k, NULL, NULL);
        if (k == ELASTORI_EDGE_CREASE && u == 6 && (v == 7 || v == 11)) break;
    }
    CHECK(e < ne);
    if (e < ne) {
        targets[e] += 2;
        CHECK_EQ_INT(elastori_check_target_closure(folded.m, targets, NULL, 100, 0, &c), ELASTORI_OK);
        interior_ends = c.open;
        printf("    one crease (%d-%d) moved 2 degrees: %d open, worst %.2e at vertex %d\n", u, v, c.open, (double)c.worst_error,
               c.worst_vertex);
        CHECK_EQ_INT(interior_ends, 2);
        CHECK(c.worst_vertex == u || c.worst_vertex == v);
        CHECK(c.worst_error > 1e-2);
    }
    CHECK_EQ_INT(elastori_check_target_closure(folded.m, NULL, NULL, 100, 0, &c), ELASTORI_ERROR_INVALID_ARGUMENT);
    free(targets);
    scene_free(&folded);
    {
        const char *files[3] = {"ethsim_herringbone", "ethsim_squarebase", "ethsim_waterbomb"};
        int closes[3] = {1, 1, 0}, i;
        for (i = 0; i < 3; ++i) {
            char path[256];
            size_t len;
            char *t;
            elastori_fold f;
            elastori_error err;
            elastori_model *m;
            real *tg;
            unsigned char *has;
            snprintf(path, sizeof path, "%s/%s.fold", FOLD_DIR, files[i]);
            t = slurp(path, &len);
            if (!t) { SKIP("../shared/fold is absent"); }
            m = model_from_text(t, len, 0, ELASTORI_SOLVER_DENSE, &f, &err);
            free(t);
            CHECK(m != NULL);
            if (!m) continue;
            tg = (real *)malloc(sizeof(real) * (size_t)elastori_edge_count(m));
            has = (unsigned char *)malloc((size_t)elastori_edge_count(m));
            elastori_fold_targets(m, &f, tg, has);
            CHECK_EQ_INT(elastori_check_target_closure(m, tg, has, 100, 0, &c), ELASTORI_OK);
            printf("    %s: %d interior vertices checked, %d open, worst %.1e\n", files[i], c.checked, c.open, (double)c.worst_error);
            CHECK(c.checked > 0);
            if (closes[i]) CHECK_EQ_INT(c.open, 0);
            else CHECK(c.open > 0 && c.worst_error > 0.1);
            free(tg); free(has);
            elastori_model_destroy(m);
            elastori_fold_free(&f);
        }
    }
}

/* The rigid state of targets that close: a Miura-ori 4x4 (tilt 45) asked for its own rigid fold
   angles is built directly from the flat sheet (no Newton iteration, no factorization) on both
   back-ends: every distance between two vertices is the folded scene's, every hinge at its
   target, 0 directions of negative curvature (E = 0). With one crease's target moved by 2
   degrees the loops open and the fold goes along the path (Newton iterations, energy > 0).
   The box pleats of ../shared/fold whose flat-folded targets close (BoxPleatPyramid,
   BoxPleatInOutWave) reach 100 % with every crease on its side. */
static void check_rigid_miura(elastori_solver solver, int open_one) {
    scene folded, flat;
    elastori_scene_params p = scene_params(ELASTORI_SCENE_MIURA, 4, 4);
    real *targets, *ang, *xf, *x, reached = -1;
    elastori_info info;
    fold_desc_edit ed;
    int e, ne, nv, i, j;
    double worst = 0, worst_dist = 0, size = 0;
    p.tilt_deg = 45;
    scene_make(&folded, &p, NULL, NULL);
    ne = elastori_edge_count(folded.m);
    nv = elastori_vertex_count(folded.m);
    targets = (real *)malloc(sizeof(real) * (size_t)ne); ang = (real *)malloc(sizeof(real) * (size_t)ne);
    xf = (real *)malloc(sizeof(real) * 3 * (size_t)nv); x = (real *)malloc(sizeof(real) * 3 * (size_t)nv);
    elastori_get_fold_angles(folded.m, targets);
    elastori_get_positions(folded.m, xf);
    p.flat = 1;
    ed.solver = solver;
    ed.flat_start = 0;
    scene_make(&flat, &p, edit_fold_desc, &ed);
    for (e = 0; open_one && e < ne; ++e) { /* the first interior crease at vertex 6 (creases have k = 1: the edit) */
        elastori_edge_kind k = ELASTORI_EDGE_DEFAULT;
        int u, v;
        elastori_edge_info(flat.m, e, &u, &v, &k, NULL, NULL);
        if (k == ELASTORI_EDGE_CREASE && u == 6 && (v == 7 || v == 11)) { targets[e] += 2; break; }
    }
    CHECK_EQ_INT(elastori_actuate(flat.m, targets, NULL, 0, 100, 0, NULL, &reached, &info), ELASTORI_OK);
    CHECK_NEAR(reached, 100, 0);
    CHECK_EQ_INT(info.status, ELASTORI_STATUS_CONVERGED);
    CHECK_LE(info.equilibrium_residual, TOL);
    CHECK_LE(info.length_residual, TOL);
    elastori_get_fold_angles(flat.m, ang);
    elastori_get_positions(flat.m, x);
    for (e = 0; e < ne; ++e) if (fabs(ang[e] - targets[e]) > worst) worst = fabs(ang[e] - targets[e]);
    for (i = 0; i < nv; ++i)
        for (j = i + 1; j < nv; ++j) {
            double a = 0, b = 0;
            int k;
            for (k = 0; k < 3; ++k) {
                a += (x[3 * i + k] - x[3 * j + k]) * (x[3 * i + k] - x[3 * j + k]);
                b += (xf[3 * i + k] - xf[3 * j + k]) * (xf[3 * i + k] - xf[3 * j + k]);
            }
            if (fabs(sqrt(a) - sqrt(b)) > worst_dist) worst_dist = fabs(sqrt(a) - sqrt(b));
            if (sqrt(b) > size) size = sqrt(b);
        }
    printf("    Miura 4x4 (tilt 45, %s)%s to 100%%: %d Newton iterations, %d factorizations, worst angle error %.1e degrees, "
           "distances %.1e of %.2f, energy %.1e, %d negative directions\n",
           solver == ELASTORI_SOLVER_DENSE ? "dense" : "sparse", open_one ? ", one target 2 degrees off," : "",
           info.newton_iterations, info.factorizations, worst, worst_dist, size, (double)elastori_bending_energy(flat.m),
           info.negative_curvature);
    if (!open_one) {
        CHECK_EQ_INT(info.newton_iterations, 0);
        CHECK_EQ_INT(info.factorizations, 0);
        CHECK_LE(worst, sizeof(real) == 4 ? 1e-3 : 1e-9);
        CHECK_LE(worst_dist, (sizeof(real) == 4 ? 1e-4 : 1e-11) * size);
        CHECK_EQ_INT(info.negative_curvature, 0);
    } else {
        CHECK(info.newton_iterations > 0);
        CHECK(elastori_bending_energy(flat.m) > 1e-8);
        CHECK(worst > 1e-3);
    }
    free(targets); free(ang); free(xf); free(x);
    scene_free(&folded); scene_free(&flat);
}

static void test_rigid_state(void) {
    const char *files[2] = {"origamisim_BoxPleatPyramid", "origamisim_BoxPleatInOutWave"};
    int i;
    check_rigid_miura(ELASTORI_SOLVER_DENSE, 0);
    check_rigid_miura(ELASTORI_SOLVER_SPARSE, 0);
    check_rigid_miura(ELASTORI_SOLVER_DENSE, 1);
    for (i = 0; i < 2; ++i) {
        elastori_fold f;
        elastori_model *m;
        elastori_info info;
        real *tg = NULL, *ang;
        unsigned char *has = NULL;
        int e, ne, wrong = 0, driven = 0, absent;
        double worst = 0;
        m = shared_model(files[i], ELASTORI_SOLVER_SPARSE, &f, &tg, &has, &absent);
        if (absent) { SKIP("../shared/fold is absent"); }
        CHECK(m != NULL);
        if (!m) continue;
        ne = elastori_edge_count(m);
        ang = (real *)malloc(sizeof(real) * (size_t)ne);
        check_folds_to(m, tg, has, 100, TOL, &info);
        elastori_get_fold_angles(m, ang);
        for (e = 0; e < ne; ++e) {
            if (!has[e]) continue;
            if (fabs(ang[e] - tg[e]) > worst) worst = fabs(ang[e] - tg[e]);
            if (fabs((double)tg[e]) < 1e-6) continue;
            driven++;
            if (tg[e] * ang[e] <= 0) wrong++;
        }
        printf("    %s to 100%%: %d creases, %d on the wrong side, worst angle error %.1e degrees, lengths %.1e, %d negative directions\n",
               files[i], driven, wrong, worst, (double)info.length_residual, info.negative_curvature);
        CHECK(driven > 3000);
        CHECK_EQ_INT(wrong, 0);
        CHECK_LE(worst, 0.1);
        CHECK_EQ_INT(info.negative_curvature, 0);
        free(tg); free(ang); free(has);
        elastori_model_destroy(m);
        elastori_fold_free(&f);
    }
}

/* The rigid state is on the folding path: ../shared/fold's square base and herringbone (both
   flat-folded at 100 %), built at 100 % and unfolded to 75 %, reach the state that folding
   from the flat sheet to 75 % reaches (fold angles within 1e-6 degrees), every crease on its
   side. */
static void test_unfold_from_flat_folded(void) {
    const char *files[2] = {"ethsim_squarebase", "ethsim_herringbone"};
    int i;
    for (i = 0; i < 2; ++i) {
        elastori_fold f, f2;
        elastori_model *m, *m2;
        elastori_info info, info2;
        real *tg = NULL, *tg2 = NULL, *a, *a2, reached = -1, reached2 = -1;
        unsigned char *has = NULL, *has2 = NULL;
        int e, ne, wrong = 0, absent;
        double diff = 0;
        m = shared_model(files[i], ELASTORI_SOLVER_SPARSE, &f, &tg, &has, &absent);
        if (absent) { SKIP("../shared/fold is absent"); }
        m2 = shared_model(files[i], ELASTORI_SOLVER_SPARSE, &f2, &tg2, &has2, &absent);
        CHECK(m != NULL && m2 != NULL);
        if (!m || !m2) continue;
        ne = elastori_edge_count(m);
        a = (real *)malloc(sizeof(real) * (size_t)ne); a2 = (real *)malloc(sizeof(real) * (size_t)ne);
        CHECK_EQ_INT(elastori_actuate(m, tg, has, 0, 100, 0, NULL, &reached, &info), ELASTORI_OK);
        CHECK_NEAR(reached, 100, 0);
        CHECK_EQ_INT(info.newton_iterations, 0); /* the rigid state */
        CHECK_EQ_INT(elastori_actuate(m, tg, has, 100, 75, 0, NULL, &reached, &info), ELASTORI_OK);
        CHECK_EQ_INT(elastori_actuate(m2, tg, has, 0, 75, 0, NULL, &reached2, &info2), ELASTORI_OK);
        CHECK_NEAR(reached, 75, 0);
        CHECK_NEAR(reached2, 75, 0);
        CHECK_EQ_INT(info.status, ELASTORI_STATUS_CONVERGED);
        CHECK_LE(info.equilibrium_residual, TOL);
        CHECK_LE(info.length_residual, TOL);
        elastori_get_fold_angles(m, a);
        elastori_get_fold_angles(m2, a2);
        for (e = 0; e < ne; ++e) {
            if (fabs(a[e] - a2[e]) > diff) diff = fabs(a[e] - a2[e]);
            if (has[e] && fabs((double)tg[e]) > 1e-6 && tg[e] * a[e] <= 0) wrong++;
        }
        printf("    %s 100 -> 75%%: %d Newton iterations, equilibrium %.1e, %d on the wrong side, fold angles within %.1e degrees "
               "of 0 -> 75%%\n", files[i], info.newton_iterations, (double)info.equilibrium_residual, wrong, diff);
        CHECK(info.newton_iterations > 0);
        CHECK_EQ_INT(wrong, 0);
        CHECK_LE(diff, 1e-6);
        free(tg); free(a); free(a2); free(has); free(tg2); free(has2);
        elastori_model_destroy(m); elastori_model_destroy(m2);
        elastori_fold_free(&f); elastori_fold_free(&f2);
    }
}

/* Every allocation of the reader made to fail in turn: a clean error each time, nothing leaked. */
typedef struct counting {
    int calls, fail_at;
    long outstanding;
} counting;
static void *count_alloc(size_t n, void *u) {
    counting *c = (counting *)u;
    if (++c->calls == c->fail_at) return NULL;
    c->outstanding++;
    return malloc(n);
}
static void count_free(void *p, size_t n, void *u) {
    counting *c = (counting *)u;
    (void)n;
    if (p) c->outstanding--;
    free(p);
}

static void test_reader_allocation_failures(void) {
    int k, total, failures = 0;
    counting c = {0, 0, 0};
    elastori_allocator al;
    elastori_fold f;
    elastori_error err;
    al.alloc = count_alloc; al.free = count_free; al.user = &c;
    CHECK_EQ_INT(elastori_fold_read(square_base, strlen(square_base), 0, &al, &f, &err), ELASTORI_OK);
    total = c.calls;
    elastori_fold_free(&f);
    CHECK_EQ_INT(c.outstanding, 0);
    for (k = 1; k <= total; ++k) {
        elastori_result r;
        c.calls = 0; c.fail_at = k; c.outstanding = 0;
        r = elastori_fold_read(square_base, strlen(square_base), 0, &al, &f, &err);
        if (r == ELASTORI_OK) elastori_fold_free(&f);
        else {
            failures++;
            CHECK_EQ_INT(r, ELASTORI_ERROR_OUT_OF_MEMORY);
            CHECK(f.block == NULL);
            CHECK(strstr(err.message, "memory") != NULL);
        }
        CHECK_EQ_INT(c.outstanding, 0);
    }
    printf("    %d allocations in one read; each made to fail: %d clean errors, no leak\n", total, failures);
    CHECK_EQ_INT(failures, total);
}

/* The sparse rank on every shared file that loads: it answers at every size, and on the files
   the dense back-end affords (up to 400 vertices) it lies between the dense ranks ten times
   above and below its threshold (2 sqrt(eps) sigma_max), equal to the default dense rank where
   no singular value lies in between. */
static void test_shared_files_rank(void) {
    DIR *dir = opendir(FOLD_DIR);
    const char *name;
    char *text;
    size_t len;
    int answered = 0, compared = 0;
    double band = 2 * sqrt((double)ELASTORI__EPS);
    if (!dir) SKIP("../shared/fold is absent");
    while (next_shared_file(dir, &name, &text, &len)) {
        elastori_fold fold;
        elastori_error err;
        elastori_model *ms, *md;
        int rs = -1, ns = -1, rd = -1, lo = -1, hi = -1;
        if (!text) continue;
        ms = model_from_text(text, len, 0, ELASTORI_SOLVER_SPARSE, &fold, &err);
        if (!ms) { free(text); continue; }
        elastori_fold_free(&fold);
        CHECK_EQ_INT(elastori_rank(ms, NULL, &rs, &ns), ELASTORI_OK);
        CHECK(rs > 0 && ns >= 0 && rs + ns == elastori_unknown_count(ms));
        answered++;
        if (elastori_vertex_count(ms) <= 400 && (md = model_from_text(text, len, 0, ELASTORI_SOLVER_DENSE, &fold, &err)) != NULL) {
            elastori_settings st = elastori_default_settings();
            elastori_fold_free(&fold);
            st.rank_tolerance = (real)(10 * band);
            CHECK_EQ_INT(elastori_rank(md, &st, &lo, NULL), ELASTORI_OK);
            st.rank_tolerance = (real)(band / 10);
            CHECK_EQ_INT(elastori_rank(md, &st, &hi, NULL), ELASTORI_OK);
            CHECK_EQ_INT(elastori_rank(md, NULL, &rd, NULL), ELASTORI_OK);
            CHECK(lo <= rs && rs <= hi);
            if (lo == rd) CHECK_EQ_INT(rs, rd);
            compared++;
            printf("    %s: sparse rank %d of %d, dense %d (%d..%d)\n", name, rs, rs + ns, rd, lo, hi);
            elastori_model_destroy(md);
        } else {
            printf("    %s: sparse rank %d of %d\n", name, rs, rs + ns);
        }
        elastori_model_destroy(ms);
        free(text);
    }
    closedir(dir);
    CHECK(answered > 0 && compared > 0);
}

int main(void) {
    printf("elastori FOLD tests\n");
    RUN(test_shared_files_load_or_are_refused);
    RUN(test_shared_files_rank);
    RUN(test_round_trip);
    RUN(test_decimal_comma_locale);
    RUN(test_faces_rebuilt);
    RUN(test_frames);
    RUN(test_bad_input);
    RUN(test_actuation);
    RUN(test_fold_from_flat);
    RUN(test_hypar_from_flat);
    RUN(test_equilibrated_newton_back_ends_agree);
    RUN(test_hypar_flat_drag);
    RUN(test_sparse_fold_solvers_agree);
    RUN(test_sparse_stability_count);
    RUN(test_sparse_second_order_start);
    RUN(test_shared_flat_folds);
    RUN(test_target_closure);
    RUN(test_rigid_state);
    RUN(test_unfold_from_flat_folded);
    RUN(test_reader_allocation_failures);
    return HARNESS_REPORT();
}
