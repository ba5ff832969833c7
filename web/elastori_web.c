/* The browser demo's interface to elastori.h: one model at a time, plain ints and doubles across
   the boundary, so that JavaScript needs no struct layouts. The same file compiles natively
   (web/replay.c includes it) so that the page's results can be checked against a host build.

   Every function returning int returns 0 on success; web_error() then says what went wrong. */
#define ELASTORI_IMPLEMENTATION
#include "../elastori.h"
#include <stdlib.h>
#include <string.h>

#if defined(__wasm__)
#define WEB_EXPORT(name) __attribute__((export_name(#name)))
#else
#define WEB_EXPORT(name)
#endif

/* models up to this many vertices use the dense back-end (the reference); larger ones SPARSE,
   whose frames stay in milliseconds where dense ones grow with the cube of the size */
#ifndef WEB_DENSE_LIMIT
#define WEB_DENSE_LIMIT 40
#endif

static struct {
    elastori_model *model;
    elastori_fold fold;            /* kept for its target angles while a FOLD model is loaded */
    int has_fold;
    double *positions, *reactions; /* 3 per vertex, refreshed by web_step and the setters */
    double *fold_angles;           /* per edge, degrees */
    int *edges;                    /* 3 per edge: u, v, kind */
    elastori_real *targets;        /* per edge, the file's target angles (FOLD models) */
    unsigned char *has_target;
    double fold_percent;           /* the actuation reached so far */
    elastori_info info;
    elastori_settings settings;
    char message[256];
} web;

static elastori_solver web_solver_for(int vertex_count) {
    return vertex_count <= WEB_DENSE_LIMIT ? ELASTORI_SOLVER_DENSE : ELASTORI_SOLVER_SPARSE;
}

static void web_set_message(const char *what, const char *detail) {
    size_t n = strlen(what), k = detail ? strlen(detail) : 0;
    if (n > 100) n = 100;
    if (k > sizeof web.message - n - 3) k = sizeof web.message - n - 3;
    memcpy(web.message, what, n);
    if (k) { web.message[n] = ':'; web.message[n + 1] = ' '; memcpy(web.message + n + 2, detail, k); n += k + 2; }
    web.message[n] = 0;
}

static void web_unload(void) {
    if (web.model) elastori_model_destroy(web.model);
    if (web.has_fold) elastori_fold_free(&web.fold);
    free(web.positions); free(web.reactions); free(web.fold_angles); free(web.edges);
    free(web.targets); free(web.has_target);
    memset(&web, 0, sizeof web);
}

#ifdef ELASTORI_FLOAT
#error "the web demo is built in double: its buffers are handed to JavaScript as Float64Array"
#endif

static void web_refresh(void) {
    elastori_get_positions(web.model, web.positions);
    elastori_get_reactions(web.model, web.reactions);
    elastori_get_fold_angles(web.model, web.fold_angles);
}

/* Takes ownership of a built desc: creates the model and the per-vertex outputs. */
static int web_build(elastori_model_desc *desc) {
    elastori_error err;
    int nv, ne, e;
    desc->solver = web_solver_for(desc->vertex_count);
    if (elastori_model_create(desc, NULL, &web.model, &err) != ELASTORI_OK) {
        web_set_message("model", err.message);
        return 1;
    }
    nv = elastori_vertex_count(web.model);
    ne = elastori_edge_count(web.model);
    web.positions = (double *)malloc(sizeof(double) * 3 * (size_t)nv);
    web.reactions = (double *)malloc(sizeof(double) * 3 * (size_t)nv);
    web.fold_angles = (double *)malloc(sizeof(double) * (size_t)ne);
    web.edges = (int *)malloc(sizeof(int) * 3 * (size_t)ne);
    if (!web.positions || !web.reactions || !web.fold_angles || !web.edges) {
        web_set_message("model", "out of memory");
        return 1;
    }
    for (e = 0; e < ne; ++e) {
        elastori_edge_kind kind = ELASTORI_EDGE_DEFAULT;
        elastori_edge_info(web.model, e, &web.edges[3 * e], &web.edges[3 * e + 1], &kind, NULL, NULL);
        web.edges[3 * e + 2] = (int)kind;
    }
    web.settings = elastori_default_settings();
    web_refresh();
    return 0;
}

/* A generated scene: kind 1 Miura-ori, 2 eggbox (elastori_scene_kind), m x n panels. Grid scenes
   get the paper's Fig. 5 supports: the four corners and the middles of the two sides along x. */
WEB_EXPORT(web_load_scene) int web_load_scene(int kind, int m, int n) {
    elastori_scene_params sp;
    elastori_model_desc desc;
    elastori_error err;
    elastori_real *coords = NULL;
    int *sizes = NULL, *fv = NULL, nv, nf, ni, rc = 1;
    web_unload();
    memset(&sp, 0, sizeof sp);
    sp.kind = (elastori_scene_kind)kind;
    sp.m = m;
    sp.n = n;
    if (elastori_scene_counts(&sp, &nv, &nf, &ni, &err) != ELASTORI_OK) { web_set_message("scene", err.message); return 1; }
    coords = (elastori_real *)malloc(sizeof *coords * 3 * (size_t)nv);
    sizes = (int *)malloc(sizeof *sizes * (size_t)nf);
    fv = (int *)malloc(sizeof *fv * (size_t)ni);
    if (!coords || !sizes || !fv) web_set_message("scene", "out of memory");
    else if (elastori_scene_generate(&sp, coords, sizes, fv, &desc, &err) != ELASTORI_OK) web_set_message("scene", err.message);
    else if (web_build(&desc) == 0) {
        const int grid = m + 1, supports[6] = {0, m, n * grid, n * grid + m, (n / 2) * grid, (n / 2) * grid + m};
        int i;
        for (i = 0; i < 6; ++i) elastori_set_support(web.model, supports[i], 1);
        web_refresh();
        rc = 0;
    }
    free(coords); free(sizes); free(fv);
    if (rc) web_unload();
    return rc;
}

/* A FOLD text (frame 0). Supports and anchors named in the file are applied; creases get
   stiffness 1 when the file gives target angles (so that web_fold_to can drive them), else 0. */
WEB_EXPORT(web_load_fold) int web_load_fold(const char *text, int len) {
    elastori_model_desc desc = {0};
    elastori_error err;
    int e, any_target = 0, ne;
    web_unload();
    if (elastori_fold_read(text, (size_t)len, 0, NULL, &web.fold, &err) != ELASTORI_OK) {
        web_set_message("FOLD", err.message);
        return 1;
    }
    web.has_fold = 1;
    for (e = 0; e < web.fold.edge_count; ++e) any_target |= web.fold.edge_has_angle[e] && web.fold.edge_fold_angle[e] != 0;
    elastori_fold_desc(&web.fold, any_target ? 1 : 0, 1, &desc);
    if (web_build(&desc) != 0) { web_unload(); return 1; }
    if (elastori_fold_apply(web.model, &web.fold) != ELASTORI_OK) {
        web_set_message("FOLD", elastori_model_error(web.model));
        web_unload();
        return 1;
    }
    ne = elastori_edge_count(web.model);
    web.targets = (elastori_real *)malloc(sizeof *web.targets * (size_t)ne);
    web.has_target = (unsigned char *)malloc((size_t)ne);
    if (!web.targets || !web.has_target) { web_set_message("FOLD", "out of memory"); web_unload(); return 1; }
    elastori_fold_targets(web.model, &web.fold, web.targets, web.has_target);
    web_refresh();
    return 0;
}

WEB_EXPORT(web_error) const char *web_error(void) { return web.message; }
WEB_EXPORT(web_vertex_count) int web_vertex_count(void) { return web.model ? elastori_vertex_count(web.model) : 0; }
WEB_EXPORT(web_edge_count) int web_edge_count(void) { return web.model ? elastori_edge_count(web.model) : 0; }
WEB_EXPORT(web_triangle_count) int web_triangle_count(void) { return web.model ? elastori_triangle_count(web.model) : 0; }
WEB_EXPORT(web_triangles) const int *web_triangles(void) { return web.model ? elastori_triangles(web.model) : NULL; }
WEB_EXPORT(web_edges) const int *web_edges(void) { return web.edges; }
WEB_EXPORT(web_positions) const double *web_positions(void) { return web.positions; }
WEB_EXPORT(web_reactions) const double *web_reactions(void) { return web.reactions; }
WEB_EXPORT(web_fold_angles) const double *web_fold_angles(void) { return web.fold_angles; }
WEB_EXPORT(web_has_targets) int web_has_targets(void) {
    int e, ne = web_edge_count();
    if (!web.has_target) return 0;
    for (e = 0; e < ne; ++e)
        if (web.has_target[e]) return 1;
    return 0;
}
WEB_EXPORT(web_is_support) int web_is_support(int v) { return web.model ? elastori_is_support(web.model, v) : 0; }
WEB_EXPORT(web_is_anchor) int web_is_anchor(int v) { return web.model ? elastori_is_anchor(web.model, v) : 0; }
WEB_EXPORT(web_solver) int web_solver(void) {
    return (int)web_solver_for(web_vertex_count());
}

static int web_check(elastori_result r) {
    if (r == ELASTORI_OK) return 0;
    web_set_message(elastori_result_string(r), web.model ? elastori_model_error(web.model) : "no model");
    return 1;
}

WEB_EXPORT(web_toggle_support) int web_toggle_support(int v) {
    if (!web.model) return web_check(ELASTORI_ERROR_INVALID_ARGUMENT);
    if (web_check(elastori_set_support(web.model, v, !elastori_is_support(web.model, v)))) return 1;
    web_refresh();
    return 0;
}

/* An anchor holds the vertex where it is now. */
WEB_EXPORT(web_toggle_anchor) int web_toggle_anchor(int v) {
    elastori_real p[3];
    if (!web.model || v < 0 || v >= elastori_vertex_count(web.model)) return web_check(ELASTORI_ERROR_INVALID_ARGUMENT);
    if (elastori_is_anchor(web.model, v)) return web_check(elastori_clear_anchor(web.model, v));
    p[0] = web.positions[3 * v]; p[1] = web.positions[3 * v + 1]; p[2] = web.positions[3 * v + 2];
    return web_check(elastori_set_anchor(web.model, v, p));
}

WEB_EXPORT(web_set_drag) int web_set_drag(int v, double x, double y, double z) {
    elastori_real t[3];
    t[0] = x; t[1] = y; t[2] = z;
    if (!web.model) return web_check(ELASTORI_ERROR_INVALID_ARGUMENT);
    return web_check(elastori_set_drag(web.model, v, t));
}

WEB_EXPORT(web_clear_drags) void web_clear_drags(void) {
    if (web.model) elastori_clear_drags(web.model);
}

/* One frame. Returns the frame's status (elastori_status) or -1 on an error. */
WEB_EXPORT(web_step) int web_step(void) {
    if (!web.model || web_check(elastori_step(web.model, &web.settings, &web.info))) return -1;
    web_refresh();
    return (int)web.info.status;
}

/* Drives the file's target angles from the current fold percent to `percent`. Returns the
   percent reached (where the pattern stops when it cannot go on), or -1 on an error. */
WEB_EXPORT(web_fold_to) double web_fold_to(double percent) {
    elastori_real reached = 0;
    if (!web.model || !web.targets) { web_set_message("fold", "the model has no target angles"); return -1; }
    elastori_clear_drags(web.model);
    if (web_check(elastori_actuate(web.model, web.targets, web.has_target, web.fold_percent, percent, 0, &web.settings,
                                   &reached, &web.info)))
        return -1;
    web.fold_percent = reached;
    web_refresh();
    return reached;
}

/* Fields of the last frame's elastori_info: 0 status, 1 Newton iterations, 2 factorizations,
   3 refinements, 4 rank, 5 nullity, 6 equilibrium, 7 length, 8 anchor, 9 rigid residual,
   10 the largest of the four residuals, 11 the tolerance, 12 the share of the drag the
   projection kept (drag_projected / drag_applied; 0 with no drag: a blocked drag shows as ~0). */
WEB_EXPORT(web_info) double web_info(int field) {
    const elastori_info *i = &web.info;
    double r = i->equilibrium_residual;
    if (i->length_residual > r) r = i->length_residual;
    if (i->anchor_residual > r) r = i->anchor_residual;
    if (i->rigid_residual > r) r = i->rigid_residual;
    switch (field) {
    case 0: return (double)i->status;
    case 1: return i->newton_iterations;
    case 2: return i->factorizations;
    case 3: return i->refinements;
    case 4: return i->rank;
    case 5: return i->nullity;
    case 6: return i->equilibrium_residual;
    case 7: return i->length_residual;
    case 8: return i->anchor_residual;
    case 9: return i->rigid_residual;
    case 10: return r;
    case 11: return web.settings.tolerance;
    case 12: return i->drag_applied > 0 ? i->drag_projected / i->drag_applied : -1;
    default: return 0;
    }
}

/* Scratch memory for JavaScript (the FOLD text on its way in). */
WEB_EXPORT(web_alloc) void *web_alloc(int bytes) { return malloc(bytes > 0 ? (size_t)bytes : 1); }
WEB_EXPORT(web_free) void web_free(void *p) { free(p); }
